#pragma once
// The one progress display of every long-running tool (mocap-replay, mocap-render, mocap-export,
// mocap-calibrate, mocap-demo, mocap-record, mocap-filter-eval, the benches), on stderr:
//
//   mocap-replay  [##########....................]  33.0%  12.4 MB  4.1 s
//   mocap-record  6589 events, 655/s, 2.9 MB written  10.0 s        (no known end: no bar)
//
// On a terminal the line is redrawn in place at most 5 times a second; when stderr is not a
// terminal (a log file, CI) a line is written at most every 10 s, and the last one at Finish.
#include <chrono>
#include <cstdio>
#include <string>

namespace mocap::io {

class Progress {
 public:
  /// `label`: the tool's name (or the step). `enabled` false: nothing is ever printed.
  explicit Progress(std::string label, bool enabled = true, std::FILE* out = stderr);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// fraction in [0, 1], or < 0 when the end is not known; detail: the tool's own figures.
  void Update(double fraction, const std::string& detail = "");
  /// Changes the label (a new step); the next Update draws at once.
  void SetLabel(std::string label);
  /// Prints a line of text without breaking the bar (the bar is redrawn on the next Update).
  void Message(const std::string& text);
  /// Ends the bar's line so that other output can follow (redrawn on the next Update).
  void Break();
  /// Draws the last state and ends the line. Idempotent; the destructor calls it.
  void Finish(const std::string& detail = "");
  double elapsed_s() const;

 private:
  void Draw(double fraction, const std::string& detail);
  std::string label_;
  bool enabled_, tty_;
  std::FILE* out_;
  bool open_ = false, finished_ = false, drawn_ = false;
  double last_fraction_ = -1;
  std::string last_detail_;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace mocap::io#include "mocap/io/progress.h"

