// The operations benchmarks of issue 7, each a table:
//   mocap-bench-ops replay  [--seconds S] [--repeat K]   offline replay speed, one 15-sensor wearer
//   mocap-bench-ops scale   [--seconds S] [N ...]        one mocap-fusiond, N wearers x 15 sensors at
//                                                        100 Hz from this one load-generating process
//   mocap-bench-ops latency [--seconds S]                15 mocap-sensord + mocap-fusiond: sample
//                                                        acquisition -> posture published / received
// scale and latency send multicast: they run in a private network namespace (root), made here.
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mocap/common/flags.h"
#include "bench_support.h"
#include "mocap/link/auth.h"
#include <sys/stat.h>
#include <fstream>
#include "mocap/body_posture_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/io/clock.h"
#include "mocap/io/line_reader.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/ops/replay.h"
#include "mocap/ops/site_config.h"
#include "mocap/ops/sim_session.h"
#include "mocap/ops/supervisor.h"

using namespace mocap;
using bench::CpuSeconds;
using bench::Machine;
using bench::Median;
using bench::Percentile;
using bench::Spawn;

namespace {

const char* kUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";



double SelfCpu() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return r.ru_utime.tv_sec + r.ru_stime.tv_sec + 1e-6 * (r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}


// ------------------------------------------------------------------------------------------------
int Replay(double seconds, int repeat) {
  const std::string dir = "/tmp/mocap_bench_ops_" + std::to_string(getpid());
  mkdir(dir.c_str(), 0755);
  ops::SimSessionOptions so;
  so.duration = seconds;
  so.raw = true;
  std::fprintf(stderr, "simulating a %.0f s session of one wearer (15 sensors, MARG + RAW) ...\n", seconds);
  const std::string log = dir + "/session.lcmlog";
  ops::SimSession::WriteLog(so, log);
  ops::SimSession cal_src(so);
  ops::ReplayOptions base;
  for (const auto& [id, c] : cal_src.calibrations()) {
    const std::string f = dir + "/" + id + ".cal";
    std::ofstream(f) << sensor::FormatCalibration(c);
    base.calibration[id] = f;
  }
  std::printf("offline replay, one wearer x 15 sensors at 100 Hz, %.0f s log (%s)\n", seconds, Machine().c_str());
  std::printf("%-28s %9s %10s %12s %14s\n", "input", "samples", "wall ms", "x real time", "samples/s");
  for (int raw = 0; raw < 2; ++raw) {
    ops::ReplayOptions o = base;
    o.use_raw = raw == 1;
    o.posture_log = dir + "/postures.lcmlog";
    std::vector<double> wall;
    int64_t samples = 0;
    for (int k = 0; k < repeat; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const ops::ReplayResult r = ops::Replay(log, o);
      wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      samples = r.marg + r.raw;
    }
    const double w = Median(wall);
    std::printf("%-28s %9lld %10.1f %12.0f %14.0f\n", raw ? "RAW, recalibrated" : "calibrated MARG",
                static_cast<long long>(samples), 1e3 * w, seconds / w, samples / w);
  }
  std::printf("(median of %d runs; wall = scan + fusion + posture log, as mocap-replay runs it)\n", repeat);
  std::string out;
  ops::RunCapture({"rm", "-rf", dir}, &out);
  return 0;
}

// ------------------------------------------------------------------------------------------------
// The load generator: one wearer's 15 simulated sensors (10 s, looped) sent as N wearers.
struct Template {
  std::vector<std::vector<marg_sample_t>> per_sensor;  // [segment][sample]
};

Template MakeTemplate() {
  ops::SimSessionOptions so;
  so.duration = 10;
  so.stand = 1;
  so.transition = 1;
  so.capture_at = -1;
  ops::SimSession s(so);
  Template t;
  t.per_sensor.resize(kNumSegments);
  io::LogEvent ev;
  while (s.Next(&ev)) {
    marg_sample_t m;
    if (DecodeLcm(&m, ev.data.data(), ev.data.size())) t.per_sensor[static_cast<size_t>(m.segment)].push_back(m);
  }
  return t;
}

struct FusionTotals {
  long long received = -1, lost = 0, postures = 0;
  double p50 = NAN, p99 = NAN;
};

FusionTotals ParseFusionStop(const std::string& text) {
  FusionTotals t;
  const size_t at = text.find("stopped: ");
  if (at == std::string::npos) return t;
  long long dup = 0, ooo = 0, mal = 0;
  std::sscanf(text.c_str() + at,
              "stopped: %lld samples, %lld lost, %lld duplicate, %lld out of order, %lld malformed, %lld postures, "
              "latency p50 %lf ms p99 %lf ms",
              &t.received, &t.lost, &dup, &ooo, &mal, &t.postures, &t.p50, &t.p99);
  return t;
}


struct ScaleRow {
  int n = 0;
  int64_t sent = 0;
  FusionTotals ft;
  double wall = 0, fus_cpu = 0, gen_cpu = 0;
  double UsPerSample() const { return ft.received > 0 ? 1e6 * fus_cpu / static_cast<double>(ft.received) : NAN; }
};

struct ScaleSetup {
  double seconds;
  bool nice_generator;
  int shards;
  std::string bin, key_file;
  const Template* tpl;
};

// One run: K fusiond processes for N wearers, the generator for `seconds`; `signer` set: every
// sample signed and fusiond given the key.
ScaleRow RunScale(const ScaleSetup& su, int n, link::Signer* signer) {
  const double seconds = su.seconds;
  const int shards = su.shards;
  const bool nice_generator = su.nice_generator;
  const std::string& bin = su.bin;
  const std::string& key_file = su.key_file;
  const Template& tpl = *su.tpl;
  const bool auth = signer != nullptr;
  ScaleRow row;
  row.n = n;
    // K fusiond processes, each serving every K-th wearer (the `wearers` key).
    std::vector<pid_t> fus;
    std::vector<std::string> errs;
    for (int k = 0; k < shards; ++k) {
      errs.push_back("/tmp/mocap_bench_fusiond_" + std::to_string(getpid()) + "_" + std::to_string(k) + ".err");
      std::string list;
      for (int w = k; w < n && shards > 1; w += shards) {
        char name[16];
        std::snprintf(name, sizeof name, "w%03d", w);
        list += (list.empty() ? "" : " ") + std::string(name);
      }
      std::vector<std::string> argv = {bin + "/mocap-fusiond", "--lcm-url", kUrl, "--set", "health_period=1"};
      if (shards > 1) argv.insert(argv.end(), {"--set", "wearers=" + list});
      if (auth) argv.insert(argv.end(), {"--set", "auth_key_file=" + key_file});
      fus.push_back(Spawn(argv, errs.back()));
    }
    usleep(500000);
    // The sensors are other machines in a deployment: here they share the cores, so the generator
    // yields to fusiond (nice 10) to measure fusiond rather than the competition for the CPU.
    if (nice_generator) setpriority(PRIO_PROCESS, 0, 10);
    lcm::LCM lcm(kUrl);
    if (!lcm.good()) {
      std::fprintf(stderr, "cannot open LCM\n");
      for (pid_t p : fus) kill(p, SIGKILL);
      return row;
    }
    const int sensors = n * kNumSegments;
    std::vector<marg_sample_t> msg(static_cast<size_t>(sensors));
    std::vector<std::string> channel(static_cast<size_t>(sensors));
    for (int w = 0; w < n; ++w) {
      char name[16];
      std::snprintf(name, sizeof name, "w%03d", w);
      for (int s = 0; s < kNumSegments; ++s) {
        marg_sample_t& m = msg[static_cast<size_t>(w * kNumSegments + s)];
        m = tpl.per_sensor[static_cast<size_t>(s)][0];
        m.wearer = name;
        m.sensor_id = std::string(name) + "-" + std::string(SegmentName(*SegmentFromIndex(s)));
        channel[static_cast<size_t>(w * kNumSegments + s)] = channels::Marg(name, *SegmentFromIndex(s));
      }
    }
    std::vector<uint8_t> buf(512);
    const double cpu0 = SelfCpu();
    const int64_t period_us = 10000;  // 100 Hz
    const int64_t t0 = io::MonotonicUs() + 1000;
    const int64_t end = t0 + static_cast<int64_t>(seconds * 1e6);
    int64_t sent = 0;
    // Slot j of tick k is due at t0 + k * period + j * period / sensors: the sensors' phases spread
    // evenly over the period, as unsynchronised boards are.
    for (int64_t k = 0;; ++k) {
      const int64_t tick = t0 + k * period_us;
      if (tick >= end) break;
      for (int j = 0; j < sensors; ++j) {
        const int64_t due = tick + j * period_us / sensors;
        int64_t now = io::MonotonicUs();
        if (due > now + 200) {
          timespec ts{static_cast<time_t>(due / 1000000), static_cast<long>((due % 1000000) * 1000)};
          clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
        }
        marg_sample_t& m = msg[static_cast<size_t>(j)];
        const auto& src = tpl.per_sensor[static_cast<size_t>(j % kNumSegments)];
        const marg_sample_t& x = src[static_cast<size_t>(k) % src.size()];
        for (int a = 0; a < 3; ++a) m.gyro[a] = x.gyro[a], m.accel[a] = x.accel[a], m.mag[a] = x.mag[a];
        m.flags = x.flags;
        m.seq = k;
        m.utime = io::NowUtime();  // acquisition: now
        const int len = m.getEncodedSize();
        m.encode(buf.data(), 0, len);
        if (signer) {
          const std::string w = signer->Sign(channel[static_cast<size_t>(j)],
                                             std::string_view(reinterpret_cast<const char*>(buf.data()), static_cast<size_t>(len)));
          lcm.publish(channel[static_cast<size_t>(j)], w.data(), static_cast<unsigned>(w.size()));
        } else {
          lcm.publish(channel[static_cast<size_t>(j)], buf.data(), static_cast<unsigned>(len));
        }
        ++sent;
      }
    }
    const double gen_cpu = SelfCpu() - cpu0;
    if (nice_generator) setpriority(PRIO_PROCESS, 0, 0);
    const double wall = (io::MonotonicUs() - t0) * 1e-6;
    usleep(700000);  // what is in flight
    double fus_cpu = 0;
    for (pid_t p : fus) fus_cpu += CpuSeconds(p);
    for (pid_t p : fus) kill(p, SIGTERM);
    FusionTotals ft;
    ft.received = 0;
    for (size_t k = 0; k < fus.size(); ++k) {
      int st = 0;
      waitpid(fus[k], &st, 0);
      const FusionTotals t = ParseFusionStop(io::ReadFile(errs[k]));
      unlink(errs[k].c_str());
      if (t.received < 0) {
        ft.received = -1;
        break;
      }
      ft.received += t.received;
      ft.lost += t.lost;
      ft.p50 = std::isnan(ft.p50) ? t.p50 : std::max(ft.p50, t.p50);
      ft.p99 = std::isnan(ft.p99) ? t.p99 : std::max(ft.p99, t.p99);
    }
  row.sent = sent;
  row.ft = ft;
  row.wall = wall;
  row.fus_cpu = fus_cpu;
  row.gen_cpu = gen_cpu;
  return row;
}

void PrintScaleRow(const ScaleRow& r, const char* key) {
  const double offered = r.n * kNumSegments * 100.0;
  const long long lost = r.ft.received < 0 ? -1 : r.sent - r.ft.received;
  std::printf("%5d %8s %11.0f %11.0f %11.0f %9lld %8.3f%% %8lld %8.1f%% %9.2f %8.1f%% %9.2f %9.2f\n", r.n, key, offered,
              r.sent / r.wall, r.ft.received / r.wall, lost, 100.0 * static_cast<double>(lost) / std::max<int64_t>(1, r.sent),
              r.ft.lost, 100 * r.fus_cpu / r.wall, r.UsPerSample(), 100 * r.gen_cpu / r.wall, r.ft.p50, r.ft.p99);
  std::fflush(stdout);
}

// auth: 0 no key, 1 every run with the key, 2 each N without and with it alternately `repeat`
// times, then the medians and the ratio.
int Scale(double seconds, std::vector<int> ns, bool nice_generator, int shards, int auth, link::Mac mac, int repeat) {
  if (ns.empty()) ns = {10, 50, 100, 200};
  ScaleSetup su{seconds, nice_generator, shards, ops::SelfDir(), "/tmp/mocap_bench_ops_" + std::to_string(getpid()) + ".key", nullptr};
  std::fprintf(stderr, "simulating the template wearer ...\n");
  const Template tpl = MakeTemplate();
  su.tpl = &tpl;
  std::printf("%d mocap-fusiond, N wearers x 15 sensors at 100 Hz from one load generator, %.0f s each, loopback\n"
              "multicast in a private namespace (%s)%s%s\n", shards, seconds, Machine().c_str(),
              auth ? "; samples signed with a site key, fusiond verifying, MAC " : "", auth ? link::MacName(mac) : "");
  // A site key of this run's own (mode 0600); the generator signs, fusiond verifies.
  std::unique_ptr<link::Signer> signer;
  if (auth) {
    const std::string text = std::string(link::MacName(mac)) + " 3c1d5e7f9a0b2c4d6e8f1a3b5c7d9e0f3c1d5e7f9a0b2c4d6e8f1a3b5c7d9e0f";
    {
      std::ofstream(su.key_file) << text << "\n";
    }
    chmod(su.key_file.c_str(), 0600);
    signer = std::make_unique<link::Signer>(link::ParseSiteKey(text), link::SenderId("bench-generator"),
                                            static_cast<uint64_t>(io::NowUtime()));
  }
  std::printf("%5s %8s %11s %11s %11s %9s %9s %8s %9s %9s %9s %9s %9s\n", "N", "key", "offered/s", "sent/s", "handled/s",
              "lost", "lost %", "gaps", "fus. CPU", "us/sample", "gen. CPU", "p50 ms", "p99 ms");
  int rc = 0;
  for (int n : ns) {
    if (n < 1 || n > 1000) {
      std::fprintf(stderr, "N = %d: want 1..1000\n", n);
      return 2;
    }
    if (auth != 2) {
      const ScaleRow r = RunScale(su, n, signer.get());
      if (r.ft.received < 0) rc = 1;
      PrintScaleRow(r, auth ? link::MacName(mac) : "none");
      continue;
    }
    std::vector<double> without, with, cpu_without, cpu_with;
    for (int k = 0; k < repeat; ++k)
      for (int key = 0; key < 2; ++key) {
        const ScaleRow r = RunScale(su, n, key ? signer.get() : nullptr);
        if (r.ft.received < 0) rc = 1;
        PrintScaleRow(r, key ? link::MacName(mac) : "none");
        (key ? with : without).push_back(r.UsPerSample());
        (key ? cpu_with : cpu_without).push_back(100 * r.fus_cpu / r.wall);
      }
    const double a = Percentile(without, 0.5), b = Percentile(with, 0.5);
    std::vector<double> pair;  // each pair's ratio: the two runs of a pair saw the same machine
    for (size_t k = 0; k < with.size(); ++k) pair.push_back(with[k] / without[k]);
    std::printf("N = %d, median of %d pairs: fusiond %.3f us CPU per sample without a key, %.3f with (%s): %.3fx (%+.1f %%); "
                "%.1f %% / %.1f %% of a core; the pairs' own ratios: median %+.1f %%, range %+.1f..%+.1f %%\n", n, repeat, a, b,
                link::MacName(mac), b / a, 100 * (b / a - 1), Percentile(cpu_without, 0.5), Percentile(cpu_with, 0.5),
                100 * (Percentile(pair, 0.5) - 1), 100 * (Percentile(pair, 0) - 1), 100 * (Percentile(pair, 1) - 1));
  }
  if (auth) unlink(su.key_file.c_str());
  std::printf("offered: N x 15 x 100; sent: what the generator managed; handled: samples fusiond received and\n"
              "filtered; lost = sent - handled (kernel socket or LCM queue drops); gaps: sequence gaps fusiond saw;\n"
              "CPU: %% of one core over the run; us/sample: fusiond's CPU per sample handled (start and drain\n"
              "included); latency: fusiond's, sample acquisition -> posture published\n");
  return rc;
}

// ------------------------------------------------------------------------------------------------
int Latency(double seconds) {
  const std::string bin = ops::SelfDir();
  const std::string site_text =
      "site.name = latency-bench\nlcm_url = " + std::string(kUrl) +
      "\nwearer.ann.sensors = all\nwearer.ann.sim.gait = walk\nwearer.ann.sim.stand = 1\nwearer.ann.positioning.source = none\n"
      "fusion.health_period = 1\n";
  const ops::SiteConfig site = ops::ParseSiteConfig(site_text, "latency-bench");
  ops::PlanOptions po;
  po.bin_dir = bin;
  po.sim_epoch_utime = io::NowUtime() + 1500000;
  const auto plan = ops::Plan(site, po);
  lcm::LCM lcm(kUrl);
  if (!lcm.good()) {
    std::fprintf(stderr, "cannot open LCM\n");
    return 1;
  }
  std::mutex mu;
  std::vector<double> pub_ms, recv_ms;
  struct Rx {
    std::mutex* mu;
    std::vector<double>*pub, *recv;
    void Handle(const lcm::ReceiveBuffer* rb, const std::string&) {
      body_posture_t p;
      if (!DecodeLcm(&p, rb->data, rb->data_size) || p.utime <= 0) return;
      std::lock_guard<std::mutex> l(*mu);
      pub->push_back((p.publish_utime - p.utime) * 1e-3);
      recv->push_back((rb->recv_utime - p.utime) * 1e-3);
    }
  } rx{&mu, &pub_ms, &recv_ms};
  lcm.subscribe(channels::PostureRegex(), &Rx::Handle, &rx)->setQueueCapacity(100000);
  std::atomic<bool> done{false};
  std::thread th([&] {
    while (!done) lcm.handleTimeout(50);
  });
  ops::SupervisorOptions so;
  so.echo = false;
  so.status_period_s = 0;
  so.duration_s = seconds + 2;
  so.log_dir = "/tmp/mocap_bench_latency_" + std::to_string(getpid());
  std::atomic<bool> stop{false};
  ops::Supervisor sup(plan, so);
  std::fprintf(stderr, "running %zu processes for %.0f s ...\n", plan.size(), seconds + 2);
  sup.Run(stop);
  done = true;
  th.join();
  std::string out;
  ops::RunCapture({"rm", "-rf", so.log_dir}, &out);
  // Skip the first 2 s (start-up).
  const size_t skip = std::min(pub_ms.size(), static_cast<size_t>(200));
  std::vector<double> a(pub_ms.begin() + static_cast<long>(skip), pub_ms.end()),
      b(recv_ms.begin() + static_cast<long>(skip), recv_ms.end());
  std::printf("end-to-end latency, one wearer: 15 mocap-sensord (simulated boards, 100 Hz) + mocap-fusiond, loopback\n"
              "multicast in a private namespace, %.0f s (%s)\n", seconds, Machine().c_str());
  std::printf("%-44s %9s %9s %9s %9s\n", "", "postures", "p50 ms", "p99 ms", "max ms");
  std::printf("%-44s %9zu %9.3f %9.3f %9.3f\n", "acquisition -> posture published (fusiond)", a.size(), Percentile(a, 0.5),
              Percentile(a, 0.99), Percentile(a, 1.0));
  std::printf("%-44s %9zu %9.3f %9.3f %9.3f\n", "acquisition -> posture received (subscriber)", b.size(), Percentile(b, 0.5),
              Percentile(b, 0.99), Percentile(b, 1.0));
  std::printf("(acquisition = the newest sample's utime, stamped by mocap-sensord when it sampled the board)\n");
  return a.empty() ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string usage =
      "usage: mocap-bench-ops replay  [--seconds S (60)] [--repeat K (5)]\n"
      "       mocap-bench-ops scale   [--seconds S (10)] [--no-nice] [--shards K] [--auth | --auth-compare]\n"
      "                               [--mac siphash|blake2b] [--repeat K] [N ...]\n"
      "                               (default N = 10 50 100 200; K fusiond processes share the wearers;\n"
      "                               the generator runs at nice 10 unless --no-nice; --auth-compare runs\n"
      "                               each N without and with the key alternately, --repeat pairs (5),\n"
      "                               and prints the medians and their ratio)\n"
      "       mocap-bench-ops latency [--seconds S (20)]\n"
      "scale and latency run in a private network namespace (root).\n";
  double seconds = -1;
  int repeat = 5;
  bool no_nice = false;
  int shards = 1;
  FlagParser flags("mocap-bench-ops", usage);
  flags.SetUsage("mocap-bench-ops replay|scale|latency [options] [N ...]");
  flags.AddDouble("seconds", 0, &seconds, "length of each run, 1..600 s (default: replay 60, scale 10, latency 20)");
  flags.AddInt("repeat", 0, &repeat, "replay: runs; scale --auth-compare: pairs of runs; 1..50");
  flags.AddBool("no-nice", 0, &no_nice, "scale: run the generator at normal priority");
  flags.AddInt("shards", 0, &shards, "scale: fusiond processes sharing the wearers, 1..16");
  bool auth = false;
  flags.AddBool("auth", 0, &auth, "scale: every sample signed with a site key and fusiond verifying (link/auth.h)");
  bool auth_compare = false;
  flags.AddBool("auth-compare", 0, &auth_compare, "scale: each N without and with the key, alternately, --repeat pairs; medians and the ratio");
  std::string mac_name = "siphash";
  flags.AddString("mac", 0, &mac_name, "MAC", "scale: the site key's MAC, siphash or blake2b");
  flags.AddExit(exit_code::kOk, "done");
  flags.AddExit(exit_code::kFailure, "a run failed (no namespace, a daemon did not start)");
  flags.AddExit(exit_code::kUsage, "bad flags");
  auto pos = flags.ParseOrExit(argc, argv);
  std::vector<int> ns;
  std::string mode;
  try {
    if (pos.empty()) throw FlagError("give the mode: replay, scale or latency");
    mode = pos[0];
    if (mode != "replay" && mode != "scale" && mode != "latency") throw FlagError("unknown mode '" + mode + "'");
    for (size_t i = 1; i < pos.size(); ++i) {
      if (mode != "scale") throw FlagError("unexpected '" + pos[i] + "'");
      const int n = IntegerOrThrow<int, FlagError>(pos[i], "N");
      if (n < 1 || n > 1000) throw FlagError("N: 1..1000 wearers");
      ns.push_back(n);
    }
  } catch (const FlagError& e) {
    std::cerr << "mocap-bench-ops: " << e.what() << " (see --help)\n";
    return exit_code::kUsage;
  }
  if (seconds < 0) seconds = mode == "replay" ? 60 : mode == "scale" ? 10 : 20;
  const bool nice_generator = !no_nice;
  if (!(seconds >= 1 && seconds <= 600) || repeat < 1 || repeat > 50 || shards < 1 || shards > 16) {
    std::cerr << "mocap-bench-ops: --seconds 1..600, --repeat 1..50, --shards 1..16\n";
    return 2;
  }
  signal(SIGPIPE, SIG_IGN);
  if (mode == "replay") return Replay(seconds, repeat);
  if (mode != "scale" && mode != "latency") {
    std::cerr << usage;
    return 2;
  }
  std::string why;
  if (!ops::IsolateNetwork(&why)) {
    std::cerr << "mocap-bench-ops: cannot make a private network namespace (" << why << "); run as root\n";
    return 1;
  }
  if (mac_name != "siphash" && mac_name != "blake2b") {
    std::cerr << "mocap-bench-ops: --mac: siphash or blake2b\n";
    return 2;
  }
  const link::Mac mac = mac_name == "siphash" ? link::Mac::kSipHash : link::Mac::kBlake2b;
  return mode == "scale" ? Scale(seconds, ns, nice_generator, shards, auth_compare ? 2 : auth ? 1 : 0, mac, repeat) : Latency(seconds);
}
