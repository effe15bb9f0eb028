#pragma once
// Helpers shared by the benchmark tools that run mocap's processes: process CPU and memory from
// /proc, a child with its stderr in a file, order statistics, the machine's name for the tables.
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>

#include "mocap/common/stats.h"
#include "mocap/io/netns.h"

namespace mocap::bench {

/// User + system CPU seconds of a process so far (NaN when it is gone).
inline double CpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (s.empty()) return NAN;
  std::istringstream in(s.substr(s.rfind(')') + 2));
  std::string tok;
  long ut = 0, st = 0;
  for (int i = 3; i <= 15 && in >> tok; ++i) {
    if (i == 14) ut = std::stol(tok);
    if (i == 15) st = std::stol(tok);
  }
  return static_cast<double>(ut + st) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// Resident memory of a process, MB (NaN when it is gone).
inline double RssMb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  return NAN;
}

/// Starts argv[0] (a path) with its stderr written to err_file.
inline pid_t Spawn(const std::vector<std::string>& argv, const std::string& err_file) {
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* f = std::fopen(err_file.c_str(), "w");
    if (f) dup2(fileno(f), 2);
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}

using mocap::Percentile;  // (mocap/common/stats.h)
inline double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

/// "model name, N cores" from /proc/cpuinfo.
inline std::string Machine() {
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("model name", 0) == 0)
      return line.substr(line.find(':') + 2) + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores";
  return "unknown CPU";
}

/// A bench that sends multicast runs only in a private network namespace: outside one it runs
/// itself again inside `unshare -n` (loopback up, a multicast route on it) and returns that run's
/// exit status; inside one it returns -1 (go on). `program` names it in the error.
inline int RerunInPrivateNamespace(int argc, char** argv, const char* program) {
  if (mocap::io::OnlyLoopbackInterfaces()) return -1;
  if (std::getenv("MOCAP_BENCH_IN_NS")) {
    std::fprintf(stderr, "%s: not in a private network namespace\n", program);
    return 1;
  }
  std::string cmd = "unshare -n sh -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && MOCAP_BENCH_IN_NS=1 exec";
  for (int i = 0; i < argc; ++i) cmd += std::string(" ") + argv[i];
  cmd += "'";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : 1;
}

}  // namespace mocap::bench
