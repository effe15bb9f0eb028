// mocap-launch: starts the daemons of a site (or of some of its wearers) from the site
// configuration and supervises them until SIGINT/SIGTERM.
#include <signal.h>

#include <atomic>
#include <memory>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "mocap/common/flags.h"
#include "mocap/io/clock.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/line_reader.h"
#include "mocap/io/udpm_receiver.h"
#include "mocap/ops/site_config.h"
#include "mocap/ops/supervisor.h"

using namespace mocap;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

// One start for every process of the site, 2 s ahead (they all start within it): recorded sources
// with replay.start = site play their devices in step.
void SetSiteStart() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  char start[32];
  std::snprintf(start, sizeof start, "%.3f", static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec) + 2.0);
  setenv("MOCAP_SITE_START", start, 1);
}

int main(int argc, char** argv) {
  SetSiteStart();
  std::string config, bin_dir = ops::SelfDir(), log_dir, lcm_url, out_dir;
  std::vector<std::string> wearers;
  bool dry_run = false, check = false, no_fusion = false, render = false, record = false ,
       quiet = false;
  double duration = 0, status_period = 5, backoff_initial = 0.5, backoff_max = 30, stable = 10, stop_timeout = 5,
         watchdog = 10;
  std::string site_url;
  FlagParser flags("mocap-launch",
                   "Starts the daemons of a site from its configuration: one mocap-sensord per sensor, a\n"
                   "mocap-positiond per wearer with a positioning source, mocap-fusiond for the wearers, and\n"
                   "optionally a recorder (mocap-record or lcm-logger) and mocap-render. Every daemon's\n"
                   "configuration is checked first (errors name the site file's line and key). Supervises\n"
                   "them: a daemon that dies is restarted with exponential backoff, output is gathered line by\n"
                   "line with the process name, a status table is printed every --status-period s, and\n"
                   "SIGINT/SIGTERM stop everything cleanly.");
  flags.AddExit(exit_code::kOk, "all stopped cleanly (--check: the site configuration is sound)");
  flags.AddExit(exit_code::kFailure, "a daemon failed or died");
  flags.AddExit(exit_code::kUsage, "bad flags or site configuration (--check: what is wrong is listed)");
  flags.AddString("config", 'c', &config, "SITE.conf", "the site configuration (required)");
  flags.AddCustom("wearer", 'w', "NAME", "start only this wearer's daemons (repeatable; fusion serves just them)",
                  [&](const std::string& v) { wearers.push_back(v); });
  flags.AddBool("no-fusion", 0, &no_fusion, "do not start mocap-fusiond (it runs elsewhere)");
  std::string role;
  flags.AddString("role", 0, &role, "body|base",
                  "a field site's end (bridge.* keys): body = one wearer's body computer (-w WEARER: its sensors and\n"
                  "positioning, its fusiond where wearer.<w>.fusion_at = body, mocap-bridge up); base = the base\n"
                  "station (fusiond for the wearers fused there, mocap-bridge, renderer and logger) (default: the\n"
                  "whole site here, no bridge)");
  flags.AddBool("render", 0, &render, "also start mocap-render (render.args)");
  flags.AddBool("record", 0, &record, "also record everything (mocap-record or lcm-logger: logger.tool; logger.file)");
  flags.AddString("lcm-url", 'l', &lcm_url, "URL", "override the file's lcm_url");
  flags.AddString("log-dir", 0, &log_dir, "DIR", "write DIR/<process>.log and DIR/launch.log (default: none)");
  flags.AddString("out-dir", 0, &out_dir, "DIR", "where relative output files go (logger.file, render outputs)");
  flags.AddString("bin-dir", 0, &bin_dir, "DIR", "where the mocap executables are (default: beside mocap-launch)");
  flags.AddDouble("duration", 0, &duration, "stop everything after this many seconds (default 0 = until a signal)");
  flags.AddDouble("status-period", 0, &status_period, "seconds between status tables, 0 = none (default 5)");
  flags.AddDouble("restart-initial", 0, &backoff_initial, "first restart delay, s; doubles per failed run (default 0.5)");
  flags.AddDouble("restart-max", 0, &backoff_max, "longest restart delay, s (default 30)");
  flags.AddDouble("stable", 0, &stable, "a run this long (s) resets the backoff (default 10)");
  flags.AddDouble("stop-timeout", 0, &stop_timeout, "s to wait after SIGTERM before SIGKILL (default 5)");
  flags.AddDouble("watchdog", 0, &watchdog,
                  "s: a daemon silent this long on its health channel (stopped, wedged) is killed and restarted;\n"
                  "the launcher listens on the site's udpm:// group (0 = off) (default 10)");
  flags.AddBool("dry-run", 'n', &dry_run, "print the commands and exit");
  flags.AddBool("check", 0, &check, "check the configuration (with every daemon's own checks) and exit");
  flags.AddBool("quiet", 'q', &quiet, "do not echo the daemons' output (it still goes to --log-dir)");
  flags.SetEpilog("The site configuration's keys: see the README, section \"Site configuration\".\n");
  std::vector<ops::ProcessSpec> plan;
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (!pos.empty()) throw FlagError("unexpected argument '" + pos[0] + "'");
    if (config.empty()) throw FlagError("--config SITE.conf is required");
    if (!(duration >= 0)) throw FlagError("--duration: must be >= 0");
    if (!(backoff_initial > 0) || !(backoff_max >= backoff_initial)) throw FlagError("--restart-initial/--restart-max: want 0 < initial <= max");
    const ops::SiteConfig site = ops::ParseSiteConfig(io::ReadFile(config), config);
    site_url = lcm_url.empty() ? site.lcm_url : lcm_url;
    if (!(watchdog == 0 || (watchdog >= 2 && watchdog <= 3600))) throw FlagError("--watchdog: 0 or 2..3600 s");
    ops::PlanOptions po;
    po.bin_dir = bin_dir;
    po.only_wearers = wearers;
    po.role = role;
    po.fusion = !no_fusion;
    po.render = render;
    po.logger = record;
    po.lcm_url = lcm_url;
    po.out_dir = out_dir;
    // Simulated wearers start moving together, 3 s from now (the daemons' start-up and checks).
    po.sim_epoch_utime = io::NowUtime() + 3000000;
    plan = ops::Plan(site, po);
  } catch (const std::exception& e) {
    std::cerr << "mocap-launch: " << e.what() << "\n";
    return 2;
  }
  if (dry_run) {
    for (const auto& p : plan) std::cout << "# " << p.name << "\n" << ops::CommandLine(p.argv) << "\n";
    return 0;
  }
  const std::string errors = ops::CheckPlan(plan);
  if (!errors.empty()) {
    std::cerr << "mocap-launch: " << config << ": the configuration is rejected:\n" << errors;
    return 2;
  }
  if (check) {
    std::cout << config << ": OK, " << plan.size() << " processes\n";
    return 0;
  }
  // The recorder's file is chosen once: an existing recording is never touched (the next free
  // numbered name), and a restarted recorder appends to the file of this run.
  for (auto& p : plan)
    if (p.argv[0].size() >= 12 && p.argv[0].compare(p.argv[0].size() - 12, 12, "mocap-record") == 0) {
      const std::string f = io::NextFreeLogName(p.argv.back());
      if (f != p.argv.back()) std::cerr << "mocap-launch: " << p.argv.back() << " exists: recording into " << f << "\n";
      p.argv.back() = f;
    }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  try {
    ops::SupervisorOptions so;
    so.backoff_initial_s = backoff_initial;
    so.backoff_max_s = backoff_max;
    so.stable_s = stable;
    so.status_period_s = status_period;
    so.log_dir = log_dir;
    so.echo = !quiet;
    so.duration_s = duration;
    so.stop_timeout_s = stop_timeout;
    // The watchdog hears the daemons on the site's group (udpm:// only: other providers are not
    // watched). Bounded like every receiver: the reassembler's limits, a drain per tick.
    std::unique_ptr<io::UdpmReceiver> rx;
    io::UdpmAddress addr;
    if (io::ParseUdpmUrl(site_url, &addr)) {
      if (addr.recv_buf_size == 0) addr.recv_buf_size = 8 << 20;
      rx = std::make_unique<io::UdpmReceiver>(addr);
      so.watchdog_s = watchdog;
    } else {
      if (watchdog > 0) std::cerr << "mocap-launch: " << site_url << " is not udpm://: no watchdog\n";
      for (auto& p : plan) p.start_after_heard.clear();  // nothing to hear them with
    }
    ops::Supervisor* sup_ptr = nullptr;
    so.tick = [&](double) {
      if (rx && sup_ptr) rx->Drain([&](const std::string& ch, const uint8_t* data, int size) {
          if (size >= 0) sup_ptr->Heard(ch, data, static_cast<size_t>(size));
        }, 100000);
    };
    SetSiteStart();  // now, for the run (the checks had one too)
    ops::Supervisor sup(plan, so);
    sup_ptr = &sup;
    const int rc = sup.Run(g_stop);
    std::cout << ops::Supervisor::FormatTable(sup.status());
    return rc;
  } catch (const std::exception& e) {
    std::cerr << "mocap-launch: " << e.what() << "\n";
    return 1;
  }
}
