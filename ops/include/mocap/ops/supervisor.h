#pragma once
// Starts and supervises processes (I/O: fork/exec, pipes, signals, files; used by mocap-launch and
// mocap-demo). Every process's stdout and stderr are gathered line by line, prefixed with its
// name, echoed and/or written to LOG_DIR/<name>.log. A process that dies is restarted after a
// backoff (RestartDelay; the count resets after `stable_s` of running); one that exits 0 (its own
// duration) or 2 (a configuration error: it would fail again) is not. Stop: SIGTERM stage by stage
// (ProcessSpec::stop_stage), SIGKILL after `stop_timeout_s`.
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "mocap/ops/site_config.h"

namespace mocap::ops {

struct SupervisorOptions {
  double backoff_initial_s = 0.5, backoff_max_s = 30, stable_s = 10;
  double status_period_s = 5;  // status table on stdout; 0 = never
  std::string log_dir;         // "" = no files
  bool echo = true;            // children's lines on stdout
  double duration_s = 0;       // 0 = until stop
  double stop_timeout_s = 5;
  /// Called about every 100 ms with the seconds since the start (progress, commands, Heard).
  std::function<void(double)> tick;
  /// The watchdog: a running process with a ProcessSpec::health_channel that has not been Heard
  /// on it for this long (stopped by SIGSTOP, wedged in a loop, its network gone) is killed
  /// (SIGKILL) and restarted like any process that died. 0 = off.
  double watchdog_s = 0;
  /// Longest wait for a process's ProcessSpec::start_after_heard channels; then it starts anyway
  /// (and the launch log says which channel was never heard).
  double start_gate_timeout_s = 30;
};

struct ProcessStatus {
  std::string name;
  pid_t pid = -1;
  std::string state;      // running | backoff | done | failed | stopped
  int restarts = 0;
  double uptime_s = 0;
  std::string last_exit;  // "exit 0", "signal 9", ...
  int last_code = -1;     // exit code of the last run (-1: killed by a signal or never ended)
  int watchdog_kills = 0;  // runs ended by the watchdog
  double silent_s = -1;    // since its health channel was last heard (-1: no watchdog)
  int64_t dropped = -1;    // DROPPED: from its newest health message (-1: none heard)
};

class Supervisor {
 public:
  Supervisor(std::vector<ProcessSpec> specs, SupervisorOptions opt);
  ~Supervisor();
  /// Runs until `stop` is set, the duration has passed, or every process is done/failed; then
  /// stops all. Returns 0 when every process ended cleanly (exit 0 or by our SIGTERM), else 1.
  int Run(const std::atomic<bool>& stop);
  std::vector<ProcessStatus> status() const;
  /// A message arrived on `channel`: the process whose health_channel it is lives; processes
  /// waiting for it (start_after_heard) may start.
  void Heard(const std::string& channel);
  /// The same, with the message: a health channel's node_status_t or sensor_health_t gives the
  /// process's DROPPED figure in the status table (what it says it dropped, lost, superseded,
  /// refused or rejected as malformed).
  void Heard(const std::string& channel, const void* data, size_t size);
  static std::string FormatTable(const std::vector<ProcessStatus>& st);

 private:
  struct Proc;
  void Start(Proc& p, double now);
  void Reap(double now);
  void Pump(int timeout_ms);
  void Drain(Proc& p);  // everything readable now; closes the pipe at its end
  void Line(Proc& p, const std::string& line);
  void Event(const std::string& msg);
  void StopAll();
  void Watchdog(double now);
  double Now() const;

  bool Gated(const Proc& p, double now);
  std::vector<Proc*> procs_;
  struct Listener {
    std::vector<Proc*> health;  // processes whose health_channel it is
    bool heard = false;         // (start_after_heard: heard once)
  };
  std::unordered_map<std::string, Listener> listeners_;  // every health and start-gate channel
  SupervisorOptions opt_;
  int64_t t0_us_ = 0;
  FILE* event_log_ = nullptr;
  bool stopping_ = false;
};

/// Runs argv to the end (at most timeout_s, then SIGKILL), stdout+stderr into *out. Returns the
/// exit code, 128+signal when killed, 127 when it cannot be run.
int RunCapture(const std::vector<std::string>& argv, std::string* out, double timeout_s = 30);

/// Runs argv to the end with our stdout and stderr (its progress shows). Returns the exit code,
/// 128+signal when killed, 127 when it cannot be run.
int RunForeground(const std::vector<std::string>& argv);

/// Checks every mocap daemon of the plan with its own --dump-config (the daemons validate their
/// keys). Returns "" or the errors, each naming the process, the daemon's message and the site
/// file's line the key came from.
std::string CheckPlan(const std::vector<ProcessSpec>& plan);

/// Moves this process (and what it starts afterwards) into a private network namespace whose
/// only interface is loopback, with a multicast route on it (unshare + ip; needs root), unless it
/// is in one already. False with the reason when it cannot.
bool IsolateNetwork(std::string* why);

/// The directory of the running executable.
std::string SelfDir();

}  // namespace mocap::ops
