// mocap-bench-root: root position error against a simulated walk with DGPS-like and RTK-like fix
// noise, before (the newest fix held) and after smoothing, and through a 10 s outage.
//   mocap-bench-root [--seed N]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "mocap/positioning/root_filter.h"

using namespace mocap;
using namespace mocap::positioning;

namespace {

// A walk: 1.4 m/s along a circle of 30 m radius with speed changes (stop-and-go every 20 s).
Vec3 Walk(double t) {
  const double s = 1.4 * t - 1.4 * 3.0 / (2 * M_PI) * std::sin(2 * M_PI * t / 20.0) * 1.0;  // arc length
  return {30 * std::sin(s / 30), 30 * (1 - std::cos(s / 30)), 0};
}

struct Result {
  double raw_rms = 0, smooth_rms = 0, outage_end_err = 0, outage_max_err = 0, recovery_s = 0;
  const char* state_at_5s = "";
  const char* state_at_11s = "";
};

const char* Name(RootState s) {
  switch (s) {
    case RootState::kNone: return "none";
    case RootState::kFix: return "fix";
    case RootState::kExtrapolated: return "extrapolated";
    case RootState::kLost: return "lost";
  }
  return "?";
}

Result Run(double sigma, double rate, double latency, double correlated, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 1);
  RootFilter f;
  Result r;
  Vec3 held, bias;  // bias: a slowly varying (Gauss-Markov, tau 30 s) part of the error
  const double dt = 0.01, T = 300, outage0 = 150, outage1 = 160;
  const double fix_every = 1.0 / rate;
  double next_fix = 0, e_raw = 0, e_f = 0;
  long m = 0;
  bool recovered = false;
  for (long k = 0; k * dt <= T; ++k) {
    const double t = k * dt;
    const int64_t now = static_cast<int64_t>(std::llround(t * 1e6));
    if (t >= next_fix && (t < outage0 || t >= outage1)) {
      const double a = std::exp(-fix_every / 30.0);
      for (int i = 0; i < 2; ++i) bias[i] = a * bias[i] + std::sqrt(1 - a * a) * correlated * n(rng);
      const double tv = t - latency;  // valid `latency` s ago
      held = Walk(tv) + bias + Vec3{sigma * n(rng), sigma * n(rng), 0};
      const double sg = std::sqrt(sigma * sigma + correlated * correlated);
      f.AddFix(held, {sg, sg, sg}, static_cast<int64_t>(std::llround(tv * 1e6)), now);
    }
    if (t >= next_fix) next_fix += fix_every;
    if (t < 10) continue;
    const Vec3 truth = Walk(t);
    const RootFilter::Out o = f.At(now);
    const double ef = std::hypot(o.p_W.x - truth.x, o.p_W.y - truth.y);
    if (t >= outage0 && t < outage1) {
      r.outage_max_err = std::max(r.outage_max_err, ef);
      if (std::fabs(t - (outage0 + 5)) < dt / 2) r.state_at_5s = Name(o.state);
      if (std::fabs(t - (outage1 - 0.01)) < dt / 2) r.outage_end_err = ef;
      continue;
    }
    if (t >= outage1 && !recovered) {
      if (ef < 3 * std::sqrt(sigma * sigma + correlated * correlated) && o.state == RootState::kFix) {
        recovered = true;
        r.recovery_s = t - outage1;
      }
      if (std::fabs(t - (outage1 + 1)) < dt / 2) r.state_at_11s = Name(o.state);
      continue;
    }
    e_raw += std::pow(std::hypot(held.x - truth.x, held.y - truth.y), 2);
    e_f += ef * ef;
    ++m;
  }
  r.raw_rms = std::sqrt(e_raw / m);
  r.smooth_rms = std::sqrt(e_f / m);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
    else {
      std::printf("usage: mocap-bench-root [--seed N]\nRoot position error on a simulated 300 s walk (1.4 m/s, 30 m circle,\n"
                  "stop-and-go), horizontal RMS of the newest fix held vs the smoothed root, and a 10 s outage\n"
                  "at 150 s.\n");
      return std::strcmp(argv[i], "-h") && std::strcmp(argv[i], "--help") ? 2 : 0;
    }
  }
  struct Case {
    const char* name;
    double sigma, rate, latency, correlated;
  } cases[] = {{"DGPS 0.5 m white, 5 Hz, 100 ms", 0.5, 5, 0.1, 0.0},
               {"DGPS 0.3 m white + 0.4 m slow, 5 Hz", 0.3, 5, 0.1, 0.4},
               {"RTK 2 cm, 10 Hz, 50 ms", 0.02, 10, 0.05, 0.0},
               {"RTK 2 cm, 20 Hz, 50 ms", 0.02, 20, 0.05, 0.0}};
  std::printf("%-38s | %9s %9s | %11s %11s %10s | %8s\n", "fixes", "raw RMS", "smoothed", "outage max", "at 10 s",
              "state 5 s", "recovery");
  for (const Case& c : cases) {
    const Result r = Run(c.sigma, c.rate, c.latency, c.correlated, seed);
    std::printf("%-38s | %8.3fm %8.3fm | %10.2fm %10.2fm %10s | %7.2fs\n", c.name, r.raw_rms, r.smooth_rms,
                r.outage_max_err, r.outage_end_err, r.state_at_5s, r.recovery_s);
  }
  std::printf("outage: no fixes from 150 s to 160 s; the root extrapolates 2 s, then holds (the walker goes on),\n"
              "'lost' after 10 s; recovery: time after the fixes return until the error is below 3 sigma.\n");
  return 0;
}
