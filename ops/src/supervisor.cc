#include "mocap/ops/supervisor.h"

#include "mocap/common/lcm_decode.h"
#include "mocap/io/netns.h"
#include "mocap/node_status_t.hpp"
#include "mocap/sensor_health_t.hpp"

#include <fcntl.h>
#include <sched.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <ctime>
#include <sstream>

namespace mocap::ops {

struct Supervisor::Proc {
  ProcessSpec spec;
  pid_t pid = -1;
  int fd = -1;
  std::string buf;
  std::string state = "backoff";
  int starts = 0, restarts = 0, failures = 0;
  double started = 0, next_start = 0;
  std::string last_exit;
  int last_code = -1;
  bool clean = true;  // every end so far was clean
  FILE* log = nullptr;
  double heard = -1;  // last Heard on health_channel (supervisor seconds)
  int watchdog_kills = 0;
  bool watchdog_killed = false;  // this run was ended by the watchdog
  int64_t dropped = -1;          // what its newest health message says it dropped or refused (-1: none heard)
};

namespace {
int64_t MonoUs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}
std::string Stamp() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  tm t{};
  localtime_r(&ts.tv_sec, &t);
  char b[32];
  std::snprintf(b, sizeof b, "%02d:%02d:%02d.%03ld", t.tm_hour, t.tm_min, t.tm_sec, ts.tv_nsec / 1000000);
  return b;
}
// In a forked child: run argv (searched in PATH), or say why not and exit 127. The child dies with
// its parent (a killed mocap-replay must not leave its renderer writing an MP4 for ever).
[[noreturn]] void ExecOrExit(const std::vector<std::string>& args, pid_t parent = 0) {
  if (prctl(PR_SET_PDEATHSIG, SIGTERM) != 0 || (parent != 0 && getppid() != parent)) _exit(127);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  execvp(argv[0], argv.data());
  std::fprintf(stderr, "cannot run %s: %s\n", argv[0], std::strerror(errno));
  _exit(127);
}
int ExitCode(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status); }
std::string FileName(const std::string& name) {
  std::string s = name;
  for (char& c : s)
    if (c == '/') c = '_';
  return s;
}
}  // namespace

Supervisor::Supervisor(std::vector<ProcessSpec> specs, SupervisorOptions opt) : opt_(std::move(opt)) {
  if (!opt_.log_dir.empty()) {
    // Every missing level (mkdir -p): /var/log/mocap/site on a fresh machine.
    for (size_t at = opt_.log_dir.find('/', 1); at != std::string::npos; at = opt_.log_dir.find('/', at + 1))
      mkdir(opt_.log_dir.substr(0, at).c_str(), 0755);
    mkdir(opt_.log_dir.c_str(), 0755);
    event_log_ = std::fopen((opt_.log_dir + "/launch.log").c_str(), "a");
    if (!event_log_) throw std::runtime_error("cannot write " + opt_.log_dir + "/launch.log: " + std::strerror(errno));
  }
  for (auto& s : specs) {
    auto* p = new Proc;
    p->spec = std::move(s);
    if (!opt_.log_dir.empty()) {
      const std::string f = opt_.log_dir + "/" + FileName(p->spec.name) + ".log";
      p->log = std::fopen(f.c_str(), "a");
      if (!p->log) throw std::runtime_error("cannot write " + f + ": " + std::strerror(errno));
    }
    procs_.push_back(p);
    if (!p->spec.health_channel.empty()) listeners_[p->spec.health_channel].health.push_back(p);
    for (const auto& c : p->spec.start_after_heard) listeners_[c];
  }
}

Supervisor::~Supervisor() {
  for (auto* p : procs_) {
    if (p->pid > 0) {
      kill(p->pid, SIGKILL);
      waitpid(p->pid, nullptr, 0);
    }
    if (p->fd >= 0) close(p->fd);
    if (p->log) std::fclose(p->log);
    delete p;
  }
  if (event_log_) std::fclose(event_log_);
}

double Supervisor::Now() const { return (MonoUs() - t0_us_) * 1e-6; }

void Supervisor::Event(const std::string& msg) {
  const std::string line = "[launch] " + msg + "\n";
  if (opt_.echo) {
    std::fputs(line.c_str(), stdout);
    std::fflush(stdout);
  }
  if (event_log_) {
    std::fprintf(event_log_, "%s %s", Stamp().c_str(), line.c_str());
    std::fflush(event_log_);
  }
}

void Supervisor::Line(Proc& p, const std::string& line) {
  if (opt_.echo) std::printf("[%s] %s\n", p.spec.name.c_str(), line.c_str());
  if (p.log) {
    std::fprintf(p.log, "%s %s\n", Stamp().c_str(), line.c_str());
    std::fflush(p.log);
  }
}

void Supervisor::Start(Proc& p, double now) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) {
    Event(p.spec.name + ": pipe: " + std::strerror(errno));
    p.next_start = now + 1;
    return;
  }
  std::fflush(stdout);
  std::vector<std::string> argv = p.spec.argv;
  if (p.starts > 0) argv.insert(argv.end(), p.spec.restart_args.begin(), p.spec.restart_args.end());
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    Event(p.spec.name + ": fork: " + std::strerror(errno));
    p.next_start = now + 1;
    return;
  }
  if (pid == 0) {
    // The child: output into the pipe, default signals, dies with the supervisor.
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    signal(SIGPIPE, SIG_DFL);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    ExecOrExit(argv, parent);
  }
  close(fds[1]);
  fcntl(fds[0], F_SETFL, O_NONBLOCK);
  p.fd = fds[0];
  p.pid = pid;
  p.state = "running";
  p.started = now;
  p.heard = -1;
  p.watchdog_killed = false;
  if (p.starts++ > 0) ++p.restarts;
  Event("started " + p.spec.name + " (pid " + std::to_string(pid) + ")" +
        (p.restarts ? ", restart " + std::to_string(p.restarts) : std::string()));
  if (p.log) {
    std::fprintf(p.log, "%s [launch] started pid %d: %s\n", Stamp().c_str(), pid, CommandLine(argv).c_str());
    std::fflush(p.log);
  }
}

void Supervisor::Pump(int timeout_ms) {
  std::vector<pollfd> fds;
  std::vector<Proc*> who;
  for (auto* p : procs_)
    if (p->fd >= 0) {
      fds.push_back({p->fd, POLLIN, 0});
      who.push_back(p);
    }
  if (fds.empty()) {
    if (timeout_ms > 0) usleep(timeout_ms * 1000);
    return;
  }
  if (poll(fds.data(), fds.size(), timeout_ms) <= 0) return;
  for (size_t i = 0; i < fds.size(); ++i)
    if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) Drain(*who[i]);
}

void Supervisor::Drain(Proc& p) {
  char b[4096];
  while (p.fd >= 0) {
    const ssize_t n = read(p.fd, b, sizeof b);
    if (n > 0) {
      p.buf.append(b, static_cast<size_t>(n));
      size_t nl;
      while ((nl = p.buf.find('\n')) != std::string::npos) {
        Line(p, p.buf.substr(0, nl));
        p.buf.erase(0, nl + 1);
      }
      if (p.buf.size() > 65536) {  // a process that never ends its line
        Line(p, p.buf);
        p.buf.clear();
      }
      continue;
    }
    if (n == 0) {  // all writers gone
      if (!p.buf.empty()) Line(p, p.buf);
      p.buf.clear();
      close(p.fd);
      p.fd = -1;
    }
    break;  // n < 0: nothing more for now (non-blocking)
  }
}

void Supervisor::Reap(double now) {
  // Only its own processes: the caller may have children of its own (RunCapture, a broker) whose
  // exit it waits for itself.
  for (Proc* p : procs_) {
    if (p->pid <= 0) continue;
    int st = 0;
    if (waitpid(p->pid, &st, WNOHANG) != p->pid) continue;
    // The rest of its output first (blocking: the pipe ends when it and its children are gone).
    if (p->fd >= 0) {
      fcntl(p->fd, F_SETFL, 0);
      Drain(*p);
    }
    p->pid = -1;
    const double ran = now - p->started;
    bool clean;
    if (WIFEXITED(st)) {
      p->last_code = WEXITSTATUS(st);
      p->last_exit = "exit " + std::to_string(p->last_code);
      clean = p->last_code == 0;
    } else {
      p->last_code = -1;
      p->last_exit = std::string("signal ") + std::to_string(WTERMSIG(st)) + " (" + strsignal(WTERMSIG(st)) + ")";
      clean = stopping_ && WTERMSIG(st) == SIGTERM;
    }
    if (stopping_) {
      p->state = "stopped";
      p->clean = p->clean && clean;
      Event(p->spec.name + " stopped: " + p->last_exit);
      continue;
    }
    if (p->last_code == 0) {
      p->state = "done";
      Event(p->spec.name + " finished (" + p->last_exit + ")");
    } else if (p->last_code == 2) {
      p->state = "failed";
      p->clean = false;
      Event(p->spec.name + " failed: " + p->last_exit + " (a configuration error: not restarted; see its log)");
    } else {
      p->clean = false;
      p->failures = ran >= opt_.stable_s ? 1 : p->failures + 1;
      const double d = RestartDelay(p->failures, opt_.backoff_initial_s, opt_.backoff_max_s);
      p->state = "backoff";
      p->next_start = now + d;
      char b[64];
      std::snprintf(b, sizeof b, "%.1f", d);
      Event(p->spec.name + " died: " + p->last_exit + " after " + std::to_string(static_cast<int>(ran)) +
            " s; restart in " + b + " s");
    }
  }
}

std::vector<ProcessStatus> Supervisor::status() const {
  std::vector<ProcessStatus> out;
  const double now = Now();
  for (const auto* p : procs_) {
    ProcessStatus s;
    s.name = p->spec.name;
    s.pid = p->pid;
    s.state = p->state;
    s.restarts = p->restarts;
    s.uptime_s = p->pid > 0 ? now - p->started : 0;
    s.last_exit = p->last_exit;
    s.last_code = p->last_code;
    s.watchdog_kills = p->watchdog_kills;
    if (opt_.watchdog_s > 0 && !p->spec.health_channel.empty() && p->pid > 0)
      s.silent_s = now - std::max(p->started, p->heard);
    s.dropped = p->dropped;
    out.push_back(s);
  }
  return out;
}

std::string Supervisor::FormatTable(const std::vector<ProcessStatus>& st) {
  std::ostringstream o;
  char b[256];
  std::snprintf(b, sizeof b, "%-24s %8s %-8s %8s %9s %8s %8s %9s  %s\n", "PROCESS", "PID", "STATE", "RESTARTS", "UPTIME_S",
                "SILENT_S", "WATCHDOG", "DROPPED", "LAST EXIT");
  o << b;
  for (const auto& s : st) {
    char silent[16] = "-";
    if (s.silent_s >= 0) std::snprintf(silent, sizeof silent, "%.1f", s.silent_s);
    const std::string dropped = s.dropped >= 0 ? std::to_string(s.dropped) : "-";
    std::snprintf(b, sizeof b, "%-24s %8s %-8s %8d %9.0f %8s %8d %9s  %s\n", s.name.c_str(),
                  s.pid > 0 ? std::to_string(s.pid).c_str() : "-", s.state.c_str(), s.restarts, s.uptime_s, silent,
                  s.watchdog_kills, dropped.c_str(), s.last_exit.empty() ? "-" : s.last_exit.c_str());
    o << b;
  }
  return o.str();
}

namespace {
int64_t DroppedIn(const void* data, size_t size) {
  // A sensor's health: what it lost and the input it rejected.
  sensor_health_t h;
  if (size >= 8 && DecodeLcm(&h, data, size) && h.samples_dropped >= 0 && h.malformed_input >= 0 && !h.wearer.empty())
    return h.samples_dropped + h.malformed_input;
  // A node's status: every counter named for what was dropped, lost, superseded, refused or malformed.
  node_status_t n;
  if (!DecodeLcm(&n, data, size)) return -1;
  static const char* kWords[] = {"drop", "lost", "supersed", "refused", "malformed", "auth_missing", "auth_bad_mac",
                                 "auth_replayed", "auth_too_many"};
  int64_t sum = 0;
  for (size_t i = 0; i < n.counter_names.size() && i < n.counter_values.size(); ++i)
    for (const char* w : kWords)
      if (n.counter_names[i].find(w) != std::string::npos && n.counter_values[i] > 0) {
        sum += n.counter_values[i];
        break;
      }
  return sum;
}
}  // namespace

void Supervisor::Heard(const std::string& channel, const void* data, size_t size) {
  const auto it = listeners_.find(channel);
  if (it == listeners_.end()) return;
  Heard(channel);
  if (it->second.health.empty()) return;
  const int64_t d = DroppedIn(data, size);
  if (d >= 0)
    for (Proc* p : it->second.health)
      if (p->pid > 0) p->dropped = d;
}

void Supervisor::Heard(const std::string& channel) {
  // Called for every message on the group (the launcher hears all of it): one lookup.
  const auto it = listeners_.find(channel);
  if (it == listeners_.end()) return;
  const double now = Now();
  for (Proc* p : it->second.health)
    if (p->pid > 0) p->heard = now;
  it->second.heard = true;
}

bool Supervisor::Gated(const Proc& p, double now) {
  if (p.starts > 0 || p.spec.start_after_heard.empty()) return false;
  std::string missing;
  for (const auto& c : p.spec.start_after_heard)
    if (!listeners_.at(c).heard) missing += (missing.empty() ? "" : ", ") + c;
  if (missing.empty()) return false;
  if (now < opt_.start_gate_timeout_s) return true;
  Event(p.spec.name + ": started without having heard " + missing + " (" +
        std::to_string(static_cast<int>(opt_.start_gate_timeout_s)) + " s)");
  return false;
}

void Supervisor::Watchdog(double now) {
  if (opt_.watchdog_s <= 0 || stopping_) return;
  for (auto* p : procs_) {
    if (p->pid <= 0 || p->state != "running" || p->spec.health_channel.empty() || p->watchdog_killed) continue;
    const double silent = now - std::max(p->started, p->heard);
    if (silent < opt_.watchdog_s) continue;
    // SIGKILL: a stopped (SIGSTOP) or wedged process would not act on SIGTERM.
    Event("watchdog: " + p->spec.name + " (pid " + std::to_string(p->pid) + ") silent on " + p->spec.health_channel +
          " for " + std::to_string(static_cast<int>(silent)) + " s (stopped or wedged): killed, will be restarted");
    kill(p->pid, SIGCONT);
    kill(p->pid, SIGKILL);
    p->watchdog_killed = true;
    ++p->watchdog_kills;
  }
}

void Supervisor::StopAll() {
  stopping_ = true;
  for (int stage = 0; stage <= 2; ++stage) {
    bool any = false;
    for (auto* p : procs_)
      if (p->pid > 0 && p->spec.stop_stage == stage) {
        kill(p->pid, SIGTERM);
        any = true;
      } else if (p->pid <= 0 && p->spec.stop_stage == stage && p->state == "backoff") {
        p->state = "stopped";
      }
    if (!any) continue;
    const double until = Now() + opt_.stop_timeout_s;
    auto running = [&] {
      for (auto* p : procs_)
        if (p->pid > 0 && p->spec.stop_stage == stage) return true;
      return false;
    };
    while (running() && Now() < until) {
      Pump(50);
      Reap(Now());
    }
    for (auto* p : procs_)
      if (p->pid > 0 && p->spec.stop_stage == stage) {
        Event(p->spec.name + " did not stop within " + std::to_string(static_cast<int>(opt_.stop_timeout_s)) +
              " s: SIGKILL");
        kill(p->pid, SIGKILL);
      }
    while (running()) {
      Pump(50);
      Reap(Now());
    }
  }
}

int Supervisor::Run(const std::atomic<bool>& stop) {
  t0_us_ = MonoUs();
  for (auto* p : procs_)
    if (!Gated(*p, 0)) Start(*p, 0);
  double next_status = opt_.status_period_s;
  double next_tick = 0;
  while (!stop) {
    const double now = Now();
    if (opt_.duration_s > 0 && now >= opt_.duration_s) break;
    Pump(20);
    Reap(Now());
    bool all_over = true;
    for (auto* p : procs_) {
      if (p->state == "backoff" && Now() >= p->next_start && !Gated(*p, Now())) Start(*p, Now());
      if (p->state == "running" || p->state == "backoff") all_over = false;
    }
    if (all_over) break;
    if (opt_.status_period_s > 0 && Now() >= next_status) {
      const std::string t = FormatTable(status());
      if (opt_.echo) {
        std::fputs(t.c_str(), stdout);
        std::fflush(stdout);
      }
      if (event_log_) {
        std::fputs(t.c_str(), event_log_);
        std::fflush(event_log_);
      }
      next_status += opt_.status_period_s;
    }
    if (opt_.tick && Now() >= next_tick) {
      opt_.tick(Now());
      next_tick = Now() + 0.1;
    }
    Watchdog(Now());
  }
  StopAll();
  bool clean = true;
  for (auto* p : procs_) clean = clean && p->clean && p->state != "failed";
  Event(std::string("all stopped") + (clean ? ", cleanly" : "; not all cleanly (see above)"));
  return clean ? 0 : 1;
}

int RunCapture(const std::vector<std::string>& argv, std::string* out, double timeout_s) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return 127;
  std::fflush(stdout);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return 127;
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    ExecOrExit(argv, parent);
  }
  close(fds[1]);
  const int64_t end = MonoUs() + static_cast<int64_t>(timeout_s * 1e6);
  char b[4096];
  while (true) {
    pollfd p{fds[0], POLLIN, 0};
    const int left = static_cast<int>(std::max<int64_t>(0, (end - MonoUs()) / 1000));
    if (left == 0) {
      kill(pid, SIGKILL);
      break;
    }
    if (poll(&p, 1, left) <= 0) continue;
    const ssize_t n = read(fds[0], b, sizeof b);
    if (n <= 0) break;
    out->append(b, static_cast<size_t>(n));
  }
  close(fds[0]);
  int st = 0;
  waitpid(pid, &st, 0);
  return ExitCode(st);
}

int RunForeground(const std::vector<std::string>& argv) {
  std::fflush(stdout);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return 127;
  if (pid == 0) ExecOrExit(argv, parent);
  int st = 0;
  waitpid(pid, &st, 0);
  return ExitCode(st);
}

namespace {
// "" when a file can be created at `path` (its folder exists and is writable), else why not.
std::string WhyNotWritable(const std::string& path) {
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) return "folder " + dir + ": " + std::strerror(errno);
  if (!S_ISDIR(st.st_mode)) return dir + " is not a folder";
  if (::access(dir.c_str(), W_OK) != 0) return "folder " + dir + ": " + std::strerror(errno);
  return "";
}
}  // namespace

std::string CheckPlan(const std::vector<ProcessSpec>& plan) {
  std::string errors;
  for (const auto& p : plan) {
    const std::string prog = p.argv[0].substr(p.argv[0].rfind('/') + 1);
    // Output files: the recorder's (its last argument) and the renderer's.
    std::vector<std::string> outputs;
    if (prog == "mocap-record" || prog == "lcm-logger") outputs.push_back(p.argv.back());
    for (size_t i = 1; i + 1 < p.argv.size(); ++i) {
      if (prog == "mocap-render" && (p.argv[i] == "--png" || p.argv[i] == "--mp4")) outputs.push_back(p.argv[i + 1]);
      if (prog == "mocap-fusiond" && p.argv[i] == "--set" && p.argv[i + 1].rfind("state_file=", 0) == 0 &&
          p.argv[i + 1].size() > 11)
        outputs.push_back(p.argv[i + 1].substr(11));
    }
    for (const auto& f : outputs) {
      const std::string why = WhyNotWritable(f);
      if (!why.empty()) {
        std::string from;
        for (const auto& [key, where] : p.origin) from += "\n    set by " + where;
        errors += p.name + ": cannot write " + f + ": " + why + from + "\n";
      }
    }
    if (prog != "mocap-sensord" && prog != "mocap-positiond" && prog != "mocap-fusiond") continue;
    std::vector<std::string> argv = p.argv;
    argv.push_back("--dump-config");
    std::string out;
    const int rc = RunCapture(argv, &out, 30);
    if (rc == 0) continue;
    while (!out.empty() && out.back() == '\n') out.pop_back();
    std::string from;
    for (const auto& [key, where] : p.origin)
      if (out.find(key + ":") != std::string::npos) from += "\n    set by " + where;
    errors += p.name + ": " + (rc == 127 ? out : out + from) + "\n";
  }
  return errors;
}

bool IsolateNetwork(std::string* why) {
  if (io::OnlyLoopbackInterfaces()) return true;  // already inside one
  if (unshare(CLONE_NEWNET) != 0) {
    *why = std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno);
    return false;
  }
  std::string out;
  if (RunCapture({"ip", "link", "set", "lo", "up"}, &out) != 0 ||
      RunCapture({"ip", "route", "add", "224.0.0.0/4", "dev", "lo"}, &out) != 0) {
    *why = "ip: " + out;
    return false;
  }
  if (!io::OnlyLoopbackInterfaces()) {
    *why = "the new namespace has other interfaces than lo";
    return false;
  }
  return true;
}

std::string SelfDir() {
  char b[4096];
  const ssize_t n = readlink("/proc/self/exe", b, sizeof b - 1);
  if (n <= 0) return "";
  std::string s(b, static_cast<size_t>(n));
  return s.substr(0, s.rfind('/'));
}

}  // namespace mocap::ops
