// mocap-fusiond: many sensors of many wearers -> postures. Subscribes to MOCAP/<wearer>/<segment>/MARG,
// runs one attitude filter per sensor, poses each wearer's body and publishes
// MOCAP/<wearer>/POSTURE at a steady rate and MOCAP/<wearer>/HEALTH at 1 Hz.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "fusion_node.h"
#include "mocap/common/flags.h"
#include "mocap/common/key_value.h"
#include "mocap/io/line_reader.h"

using namespace mocap;
using namespace mocap::fusion;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  FusionConfig cfg;
  std::string config_file;
  bool dump = false ;
  std::vector<std::pair<std::string, std::string>> sets;
  FlagParser flags("mocap-fusiond",
                   "The fusion process: subscribes to the MARG channels of its wearers (all wearers seen, or\n"
                   "the `wearers` list), runs one attitude filter per sensor, poses each body (the paper's\n"
                   "model) and publishes MOCAP/<wearer>/POSTURE (body_posture_t) at rate_hz and\n"
                   "MOCAP/<wearer>/HEALTH (wearer_health_t) every health_period s. Commands on MOCAP/CMD:\n"
                   "CMD_CAPTURE_REFERENCE_POSE and CMD_ALIGN_HEADING (argument: facing heading, deg),\n"
                   "CMD_RESET_FILTERS; answered on MOCAP/CMD_ACK. Configuration: defaults < -c FILE < flags.");
  flags.AddExit(exit_code::kOk, "stopped by SIGINT/SIGTERM or after duration");
  flags.AddExit(exit_code::kFailure, "a runtime error");
  flags.AddExit(exit_code::kUsage, "bad flags or configuration (the message names the key)");
  flags.AddString("config", 'c', &config_file, "FILE", "configuration file (key = value lines)");
  auto set = [&](const char* key) { return [&sets, key](const std::string& v) { sets.emplace_back(key, v); }; };
  flags.AddCustom("lcm-url", 'l', "URL", "key lcm_url", set("lcm_url"));
  flags.AddCustom("wearers", 'w', "\"A B ...\"", "key wearers", set("wearers"));
  flags.AddCustom("rate", 'r', "HZ", "key rate_hz", set("rate_hz"));
  flags.AddCustom("capture-after", 0, "S", "key capture_after (the CLI trigger of the reference pose)", set("capture_after"));
  flags.AddCustom("duration", 0, "S", "key duration", set("duration"));
  flags.AddCustom("prefix", 0, "TEXT", "key channel_prefix", set("channel_prefix"));
  flags.AddKeyValue("set", 0, "KEY=VALUE", "set any configuration key (repeatable)",
                    [&](const std::string& k, const std::string& v) { sets.emplace_back(k, v); });
  flags.AddBool("dump-config", 0, &dump, "print the effective configuration and exit");
  flags.SetEpilog("Configuration keys:\n" + FusionConfig::KeysHelp());
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (!pos.empty()) throw FlagError("unexpected argument '" + pos[0] + "'");
    if (!config_file.empty())
      for (const auto& kv : ParseKeyValues(io::ReadFile(config_file), config_file)) cfg.Set(kv.key, kv.value, kv.where);
    for (const auto& [k, v] : sets) cfg.Set(k, v, "flag");
    if (cfg.lcm_url.empty()) {
      const char* env = std::getenv("LCM_DEFAULT_URL");
      cfg.lcm_url = env ? env : "udpm://239.255.76.67:7667?ttl=0";
    }
    cfg.Validate();
  } catch (const std::exception& e) {
    std::cerr << "mocap-fusiond: " << e.what() << "\n";
    return 2;
  }
  if (dump) {
    std::cout << cfg.Dump();
    return 0;
  }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  try {
    FusionNode node(cfg);
    std::fprintf(stderr, "mocap-fusiond: %s wearers at %g Hz on %s\n", cfg.wearers.empty() ? "all" : "listed",
                 cfg.rate_hz, cfg.lcm_url.c_str());
    node.Run(g_stop);
    const auto t = node.totals();
    std::fprintf(stderr,
                 "mocap-fusiond: stopped: %lld samples, %lld lost, %lld duplicate, %lld out of order, %lld malformed, "
                 "%lld postures, latency p50 %.2f ms p99 %.2f ms, %lld clock resyncs\n",
                 static_cast<long long>(t.received), static_cast<long long>(t.lost), static_cast<long long>(t.duplicate),
                 static_cast<long long>(t.out_of_order), static_cast<long long>(t.malformed),
                 static_cast<long long>(t.postures), t.latency_p50_ms, t.latency_p99_ms,
                 static_cast<long long>(t.clock_resyncs));
  } catch (const std::exception& e) {
    std::cerr << "mocap-fusiond: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
