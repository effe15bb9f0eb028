// mocap-bench-bridge: N wearers' postures through mocap-bridge and one mosquitto, against direct
// LCM, with loss on the MQTT links. In a private network namespace (the tool re-runs itself under
// unshare -n): a broker on loopback, one body bridge per wearer (each on its own LCM group, as a
// body computer), one base bridge; this process publishes every wearer's postures at 100 Hz on
// its body group and receives them on the base group. Loss: an nft rule dropping that fraction
// of the body computers' MQTT packets both ways (TCP retransmits them: loss becomes delay, and
// latest-wins keeps a late link from queueing); the base's bridge reaches the broker on a listener
// of its own without loss (in the field it runs beside the broker). TCP tuned as a body computer
// on a radio link is (link/README.md, "Lossy links": rto_min 20 ms, rto_max 1 s) unless
// --kernel-defaults. Prints per row: postures published, delivered at the base, the
// ratio, latency p50/p99 (publish -> base) and as a ratio to direct LCM in the same run.
// Bounded: at most 200 wearers, 60 s per row.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/common/flags.h"
#include "mocap/common/number.h"
#include "mocap/io/clock.h"
#include "mocap/io/netns.h"

namespace {

struct Rx {
  std::vector<double> latency_ms;
  std::map<std::string, int64_t> count;
  void Handle(const lcm::ReceiveBuffer* rb, const std::string& ch) {
    mocap::body_posture_t p;
    if (p.decode(rb->data, 0, static_cast<int>(rb->data_size)) < 0) return;
    latency_ms.push_back(1e-3 * static_cast<double>(mocap::io::NowUtime() - p.publish_utime));
    ++count[ch];
  }
};

int Sh(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()); }

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5;
  std::string losses = "0,0.1,0.3";
  bool kernel_defaults = false;
  mocap::FlagParser flags("mocap-bench-bridge",
                          "N wearers' postures (default 10 50 100) at 100 Hz through mocap-bridge and one mosquitto, with\n"
                          "--loss of the MQTT packets dropped both ways; delivery and latency against direct LCM.\n"
                          "Runs itself in a private network namespace (root).");
  flags.SetUsage("mocap-bench-bridge [options] [WEARERS...]");
  flags.AddExit(mocap::exit_code::kOk, "measured");
  flags.AddExit(mocap::exit_code::kFailure, "a process failed to start");
  flags.AddExit(mocap::exit_code::kUsage, "bad flags");
  flags.AddDouble("seconds", 0, &seconds, "measured seconds per row, 1..60 (default 5)");
  flags.AddBool("kernel-defaults", 0, &kernel_defaults, "keep Linux's TCP retransmission timeouts (200 ms .. 120 s) and the bridges'");
  flags.AddString("loss", 0, &losses, "LIST", "fractions of MQTT packets dropped, comma-separated, 0..0.5 (default 0,0.1,0.3)");
  std::vector<int> counts;
  std::vector<double> loss;
  try {
    for (const auto& a : flags.ParseOrExit(argc, argv)) {
      int n = 0;
      if (!mocap::ParseInteger(a, &n) || n < 1 || n > 200) throw mocap::FlagError("WEARERS: 1..200");
      counts.push_back(n);
    }
    if (!(seconds >= 1 && seconds <= 60)) throw mocap::FlagError("--seconds: 1..60");
    std::stringstream ss(losses);
    for (std::string x; std::getline(ss, x, ',');) {
      const double v = mocap::NumberOrThrow<mocap::FlagError>(x, "--loss");
      if (!(v >= 0 && v <= 0.5)) throw mocap::FlagError("--loss: 0..0.5");
      loss.push_back(v);
    }
  } catch (const mocap::FlagError& e) {
    std::fprintf(stderr, "mocap-bench-bridge: %s\n", e.what());
    return mocap::exit_code::kUsage;
  }
  if (counts.empty()) counts = {10, 50, 100};
  if (const int rc = mocap::bench::RerunInPrivateNamespace(argc, argv, "mocap-bench-bridge"); rc >= 0) return rc;
  std::string self(4096, '\0');
  self.resize(static_cast<size_t>(readlink("/proc/self/exe", self.data(), self.size())));
  const std::string bridge = self.substr(0, self.rfind('/')) + "/mocap-bridge";
  const std::string dir = "/tmp/mocap_bench_bridge_" + std::to_string(getpid());
  Sh("mkdir -p " + dir);
  std::ofstream(dir + "/m.conf") << "listener 18841 127.0.0.1\nlistener 18842 127.0.0.1\nallow_anonymous true\nmax_queued_messages 1000\n"
                                     "set_tcp_nodelay true\n";
  if (!kernel_defaults) Sh("sysctl -q -w net.ipv4.tcp_rto_min_us=20000 net.ipv4.tcp_rto_max_ms=1000");  // (this namespace's)
  std::printf("postures at 100 Hz per wearer through mocap-bridge (a body bridge per wearer) and one mosquitto on "
              "loopback, %.0f s per row; TCP %s; %s\n",
              seconds, kernel_defaults ? "as Linux sets it" : "tuned for radio (rto_min 20 ms, rto_max 1 s)", mocap::bench::Machine().c_str());
  std::printf("%8s %6s | %9s | %10s %10s %8s | %8s %8s | %10s %10s\n", "wearers", "loss", "connect s", "published",
              "delivered", "ratio", "p50 ms", "p99 ms", "p50/LCM", "p99/LCM");
  for (int n : counts)
    for (double l : loss) {
      Sh("nft delete table inet mocapbench");
      if (l > 0) {
        const int every = static_cast<int>(std::lround(1.0 / l));
        // numgen random mod K < 1: about 1/K of the broker's packets, both directions.
        Sh("nft add table inet mocapbench");
        Sh("nft add chain inet mocapbench c '{ type filter hook output priority 0; }'");
        const std::string m = l == 0.3 ? "numgen random mod 10 lt 3" : "numgen random mod " + std::to_string(every) + " 0";
        Sh("nft add rule inet mocapbench c tcp dport 18841 " + m + " drop");
        Sh("nft add rule inet mocapbench c tcp sport 18841 " + m + " drop");
      }
      const pid_t broker = mocap::bench::Spawn({"/usr/sbin/mosquitto", "-c", dir + "/m.conf"}, dir + "/broker.txt");
      usleep(300000);
      const std::string base_url = "udpm://239.255.77.1:7900?ttl=0&recv_buf_size=8388608";
      std::vector<pid_t> procs;
      const std::vector<std::string> rto = kernel_defaults ? std::vector<std::string>{"--rto-min", "0", "--rto-max", "0"}
                                                           : std::vector<std::string>{};
      auto with_rto = [&](std::vector<std::string> a) {
        a.insert(a.end(), rto.begin(), rto.end());
        return a;
      };
      procs.push_back(mocap::bench::Spawn(with_rto({bridge, "--role", "base", "--site", "b", "-l", base_url, "--broker", "127.0.0.1:18842",
                                           "--status", "0.5"}),
                                          dir + "/base.txt"));
      std::vector<std::string> body_urls;
      for (int i = 0; i < n; ++i) {
        body_urls.push_back("udpm://239.255.77.2:" + std::to_string(7901 + i) + "?ttl=0");
        procs.push_back(mocap::bench::Spawn(with_rto({bridge, "--role", "body", "--wearer", "w" + std::to_string(i), "--site", "b", "-l",
                                             body_urls.back(), "--broker", "127.0.0.1:18841", "--status", "0.5"}),
                                            dir + "/body" + std::to_string(i) + ".txt"));
      }
      // Measure a running site, not its start: wait (at most 60 s) until every bridge says it is
      // connected; the rows say how long that took.
      const auto c0 = std::chrono::steady_clock::now();
      auto connected = [&](const std::string& f) {
        std::ifstream in(f);
        std::stringstream ss;
        ss << in.rdbuf();
        return ss.str().find(": connected") != std::string::npos;
      };
      for (;;) {
        int up = connected(dir + "/base.txt") ? 1 : 0;
        for (int i = 0; i < n; ++i) up += connected(dir + "/body" + std::to_string(i) + ".txt") ? 1 : 0;
        if (up == n + 1 || std::chrono::steady_clock::now() - c0 > std::chrono::seconds(60)) break;
        usleep(200000);
      }
      const double connect_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
      lcm::LCM base(base_url);
      Rx via_bridge, direct;
      base.subscribe("MOCAP/w[0-9]+/POSTURE", &Rx::Handle, &via_bridge)->setQueueCapacity(1000000);
      base.subscribe("DIRECT/.*", &Rx::Handle, &direct)->setQueueCapacity(1000000);
      std::vector<std::unique_ptr<lcm::LCM>> bodies;
      for (const auto& u : body_urls) bodies.push_back(std::make_unique<lcm::LCM>(u));
      mocap::body_posture_t p{};
      int64_t published = 0;
      const auto t0 = std::chrono::steady_clock::now();
      for (int64_t k = 0;; ++k) {
        const auto tick = t0 + std::chrono::microseconds(10000 * k);
        if (tick - t0 >= std::chrono::duration<double>(seconds)) break;
        while (std::chrono::steady_clock::now() < tick) base.handleTimeout(1);
        for (int i = 0; i < n; ++i) {
          p.wearer = "w" + std::to_string(i);
          p.seq = k;
          p.utime = p.publish_utime = mocap::io::NowUtime();
          bodies[static_cast<size_t>(i)]->publish("MOCAP/" + p.wearer + "/POSTURE", &p);
          if (i == 0) base.publish("DIRECT/" + p.wearer, &p);  // direct LCM, the same size, for the ratio
          ++published;
        }
      }
      const auto drain = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      while (std::chrono::steady_clock::now() < drain) base.handleTimeout(5);
      int64_t delivered = 0;
      for (const auto& [ch, c] : via_bridge.count) delivered += c;
      const double p50 = mocap::bench::Percentile(via_bridge.latency_ms, 0.5), p99 = mocap::bench::Percentile(via_bridge.latency_ms, 0.99);
      const double d50 = mocap::bench::Percentile(direct.latency_ms, 0.5), d99 = mocap::bench::Percentile(direct.latency_ms, 0.99);
      std::printf("%8d %5.0f%% | %9.1f | %10lld %10lld %8.4f | %8.2f %8.2f | %10.1f %10.1f\n", n, 100 * l, connect_s,
                  (long long)published,
                  (long long)delivered, static_cast<double>(delivered) / static_cast<double>(published), p50, p99, p50 / d50,
                  p99 / d99);
      std::fflush(stdout);
      for (pid_t q : procs) kill(q, SIGTERM);
      for (pid_t q : procs) waitpid(q, nullptr, 0);
      kill(broker, SIGTERM);
      waitpid(broker, nullptr, 0);
    }
  Sh("nft delete table inet mocapbench");
  Sh("rm -rf " + dir);
  return 0;
}
