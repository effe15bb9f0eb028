// mocap-sensord measured as a process: achieved publish rate, interval jitter, loss, latency to a
// subscriber and CPU, at each rate. Runs itself inside a private network namespace (unshare -n with
// a loopback multicast route; needs root) so that nothing leaves the machine.
//   mocap-bench-sensord [--seconds S] [RATE...]      (default: 10 s at 100 and 1000 Hz)
#include "bench_support.h"
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mocap/common/flags.h"
#include "mocap/io/netns.h"
#include "mocap/marg_sample_t.hpp"

using mocap::bench::CpuSeconds;

namespace {



struct Rx {
  std::vector<int64_t> acq, recv, seq;
  void Handle(const lcm::ReceiveBuffer* rb, const std::string&, const mocap::marg_sample_t* m) {
    acq.push_back(m->utime);
    recv.push_back(rb->recv_utime);
    seq.push_back(m->seq);
  }
};

double Pct(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10;
  std::vector<double> rates;
  mocap::FlagParser flags("mocap-bench-sensord",
                          "Runs mocap-sensord (simulated source) at each RATE (Hz, default 100 1000) for --seconds in a\n"
                          "private network namespace and prints the achieved rate, the jitter and the CPU it took.");
  flags.SetUsage("mocap-bench-sensord [--seconds S] [RATE ...]");
  flags.AddDouble("seconds", 0, &seconds, "length of each run, 1..600 s");
  flags.AddExit(mocap::exit_code::kOk, "done");
  flags.AddExit(mocap::exit_code::kFailure, "no private network namespace, or the daemon failed");
  flags.AddExit(mocap::exit_code::kUsage, "bad flags");
  try {
    for (const auto& r : flags.ParseOrExit(argc, argv)) {
      const double hz = mocap::NumberOrThrow<mocap::FlagError>(r, "RATE");
      if (!(hz >= 1 && hz <= 10000)) throw mocap::FlagError("RATE: 1..10000 Hz");
      rates.push_back(hz);
    }
    if (!(seconds >= 1 && seconds <= 600)) throw mocap::FlagError("--seconds: 1..600");
  } catch (const mocap::FlagError& e) {
    std::fprintf(stderr, "mocap-bench-sensord: %s\n", e.what());
    return mocap::exit_code::kUsage;
  }
  if (rates.empty()) rates = {100, 1000};
  if (!mocap::io::OnlyLoopbackInterfaces()) {
    if (getenv("MOCAP_BENCH_IN_NS")) {
      std::fprintf(stderr, "mocap-bench-sensord: not in a private network namespace\n");
      return 1;
    }
    // Re-run inside a private namespace with a loopback multicast route.
    std::string cmd = "unshare -n sh -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && MOCAP_BENCH_IN_NS=1 exec";
    for (int i = 0; i < argc; ++i) cmd += std::string(" ") + argv[i];
    cmd += "'";
    const int st = std::system(cmd.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : 1;
  }
  std::string self(4096, '\0');
  self.resize(readlink("/proc/self/exe", self.data(), self.size()));
  const std::string daemon = self.substr(0, self.rfind('/')) + "/mocap-sensord";
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  std::printf("mocap-sensord, sim source (BVH run clip), over udpm:// on loopback; %.0f s per rate; %ld cores, host %s\n",
              seconds, sysconf(_SC_NPROCESSORS_ONLN), host);
  std::printf("%8s | %10s %8s | %10s %10s %10s | %10s %10s | %8s\n", "rate Hz", "achieved", "lost", "jitter us",
              "p99 |dt-T|", "max |dt-T|", "lat p50 us", "lat p99 us", "CPU %");
  int port = 7790;
  for (double rate : rates) {
    const std::string url = "udpm://239.255.76.67:" + std::to_string(port++) + "?ttl=0&recv_buf_size=4194304";
    lcm::LCM lcm(url);
    if (!lcm.good()) return 1;
    Rx rx;
    lcm.subscribe("BENCH/MOCAP/b/l_foot/MARG", &Rx::Handle, &rx);
    const pid_t pid = fork();
    if (pid == 0) {
      const std::string r = std::to_string(rate);
      execl(daemon.c_str(), daemon.c_str(), "--lcm-url", url.c_str(), "--wearer", "b", "--segment", "l_foot", "--rate",
            r.c_str(), "--prefix", "BENCH/", "--log-level", "warn", nullptr);
      _exit(127);
    }
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(seconds + 1)) lcm.handleTimeout(50);
    const double cpu = CpuSeconds(pid);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    kill(pid, SIGTERM);
    int st = 0;
    waitpid(pid, &st, 0);
    // Skip the first second (start-up).
    size_t first = 0;
    while (first < rx.acq.size() && rx.acq[first] - rx.acq[0] < 1000000) ++first;
    std::vector<double> dev, lat;
    long lost = 0;
    for (size_t i = first + 1; i < rx.acq.size(); ++i) {
      dev.push_back(std::fabs(static_cast<double>(rx.acq[i] - rx.acq[i - 1]) - 1e6 / rate));
      lost += rx.seq[i] - rx.seq[i - 1] - 1;
    }
    for (size_t i = first; i < rx.acq.size(); ++i) lat.push_back(static_cast<double>(rx.recv[i] - rx.acq[i]));
    double sd = 0;
    for (size_t i = first + 1; i < rx.acq.size(); ++i) {
      const double d = static_cast<double>(rx.acq[i] - rx.acq[i - 1]) - 1e6 / rate;
      sd += d * d;
    }
    sd = std::sqrt(sd / std::max<size_t>(1, rx.acq.size() - first - 1));
    const double span = 1e-6 * static_cast<double>(rx.acq.back() - rx.acq[first]);
    std::printf("%8.0f | %10.2f %8ld | %10.1f %10.1f %10.1f | %10.0f %10.0f | %8.2f\n", rate,
                (rx.acq.size() - first - 1) / span, lost, sd, Pct(dev, 0.99), Pct(dev, 1.0), Pct(lat, 0.5),
                Pct(lat, 0.99), 100 * cpu / wall);
  }
  std::printf("jitter: std. deviation of the interval between acquisition timestamps; latency: acquisition to\n"
              "subscriber receive; CPU: the daemon's user+system time over the run, %% of one core.\n");
  return 0;
}
