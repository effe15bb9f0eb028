#pragma once
// Test helpers: run an executable as a child process with its stdout and stderr in a file, wait for
// it with a timeout, read a file whole. Shared by the tests that exercise daemons as processes.
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace mocap::test {

struct Proc {
  pid_t pid = -1;
  std::string err_path;  // the child's stdout + stderr
};

/// Starts `bin` (searched in PATH when it has no '/') with `args`; output goes to `err_path`.
inline Proc Spawn(const std::string& bin, const std::vector<std::string>& args, const std::string& err_path) {
  Proc p;
  p.err_path = err_path;
  p.pid = fork();
  if (p.pid == 0) {
    // Dies with the test: a test that fails or times out (ctest kills it) leaves no daemon behind.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    const int fd = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 2);
    dup2(fd, 1);
    for (int f = 3; f < 1024; ++f) close(f);
    std::vector<char*> av;
    av.push_back(const_cast<char*>(bin.c_str()));
    for (const auto& a : args) av.push_back(const_cast<char*>(a.c_str()));
    av.push_back(nullptr);
    execvp(bin.c_str(), av.data());
    _exit(127);
  }
  return p;
}

/// The exit status; -1 when killed by a signal; -2 after SIGKILL at the timeout.
inline int Wait(const Proc& p, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int st = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(p.pid, &st, WNOHANG) == p.pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(p.pid, SIGKILL);
  waitpid(p.pid, &st, 0);
  return -2;
}

/// Waits until process `pid` holds `path` (a symlink is followed: the pty a "device" link names)
/// open; false after timeout_s. For tests that write to a serial device only once the daemon is
/// reading it (a loaded machine starts a daemon late).
inline bool WaitUntilOpen(pid_t pid, const std::string& path, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    char target[4096];
    if (realpath(path.c_str(), target)) {
      const std::string dir = "/proc/" + std::to_string(pid) + "/fd";
      if (DIR* d = opendir(dir.c_str())) {
        bool found = false;
        while (dirent* e = readdir(d)) {
          char buf[4096];
          const ssize_t n = readlink((dir + "/" + e->d_name).c_str(), buf, sizeof buf - 1);
          if (n > 0 && std::string(buf, static_cast<size_t>(n)) == target) found = true;
        }
        closedir(d);
        if (found) return true;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

inline std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Waits until the file at `path` (a child's stderr) contains `text`: a process's own word that it
/// is ready, instead of a start-up sleep. False after timeout_s.
inline bool WaitForText(const std::string& path, const std::string& text, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (Slurp(path).find(text) == std::string::npos) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace mocap::test
