#include "mocap/io/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace mocap::io {

Progress::Progress(std::string label, bool enabled, std::FILE* out)
    : label_(std::move(label)), enabled_(enabled), tty_(enabled && isatty(fileno(out))), out_(out),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

Progress::~Progress() { Finish(last_detail_); }

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::SetLabel(std::string label) {
  if (label == label_) return;
  if (open_) std::fputc('\n', out_);
  open_ = false;
  drawn_ = false;
  label_ = std::move(label);
}

void Progress::Update(double fraction, const std::string& detail) {
  if (!enabled_ || finished_) return;
  last_fraction_ = fraction;
  last_detail_ = detail;
  const auto now = std::chrono::steady_clock::now();
  const auto period = tty_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(10000);
  if (drawn_ && now - last_draw_ < period) return;
  last_draw_ = now;
  Draw(fraction, detail);
}

void Progress::Draw(double fraction, const std::string& detail) {
  constexpr int kWidth = 30;
  std::string line = label_;
  if (fraction >= 0) {
    const double f = std::clamp(std::isfinite(fraction) ? fraction : 0.0, 0.0, 1.0);
    const int n = static_cast<int>(f * kWidth + 0.5);
    char pct[16];
    std::snprintf(pct, sizeof pct, "%5.1f%%", 100 * f);
    line += "  [" + std::string(n, '#') + std::string(kWidth - n, '.') + "] " + pct;
  }
  if (!detail.empty()) line += "  " + detail;
  char t[32];
  std::snprintf(t, sizeof t, "  %.1f s", elapsed_s());
  line += t;
  if (tty_) std::fprintf(out_, "\r%s\033[K", line.c_str());
  else std::fprintf(out_, "%s\n", line.c_str());
  std::fflush(out_);
  open_ = tty_;
  drawn_ = true;
}

void Progress::Break() {
  if (open_) std::fputc('\n', out_);
  std::fflush(out_);
  open_ = false;
  drawn_ = false;
}

void Progress::Message(const std::string& text) {
  if (!enabled_) return;
  Break();
  std::fprintf(out_, "%s\n", text.c_str());
  std::fflush(out_);
}

void Progress::Finish(const std::string& detail) {
  if (!enabled_ || finished_) return;
  if (drawn_ || !detail.empty()) Draw(last_fraction_, detail.empty() ? last_detail_ : detail);
  if (open_) std::fputc('\n', out_);
  std::fflush(out_);
  open_ = false;
  finished_ = true;
}

}  // namespace mocap::io
