// mocap-bench-root: root position error against the simulated walk of mocap::positioning's
// FixSimulator (the receiver mocap-positiond simulates) with DGPS-like and RTK-like fixes, before
// (the newest fix held) and after smoothing with the RootFilter mocap-fusiond uses, and through a
// 10 s outage. Prints a table; --plot writes the error over time around the outage as a PNG.
//   mocap-bench-root [--seed N] [--plot FILE.png]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "mocap/common/flags.h"
#include "mocap/positioning/fix_simulator.h"
#include "mocap/positioning/root_filter.h"
#include "mocap/render/plot.h"

using namespace mocap;
using namespace mocap::positioning;

namespace {

constexpr double kOutage0 = 150, kOutage1 = 160, kDuration = 300, kDt = 0.01;

struct Result {
  double raw_rms = 0, smooth_rms = 0, outage_end_err = 0, outage_max_err = 0, recovery_s = -1;
  const char* state_at_5s = "";
  std::vector<double> t, e_raw, e_smooth;  // 140..180 s, for the plot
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

Result Run(FixSimulatorConfig c) {
  c.outages = {{kOutage0, kOutage1}};
  FixSimulator sim(c);
  RootFilter f;
  Result r;
  SimulatedFix next = sim.Next();
  Vec3 held;
  bool have_held = false;
  double e_raw = 0, e_f = 0;
  long m = 0;
  const double sigma = next.sigma.x;
  for (long k = 0; k * kDt <= kDuration; ++k) {
    const double t = k * kDt;
    const int64_t now = std::llround(t * 1e6);
    while (next.t_available <= t + 1e-9) {
      f.AddFix(next.p_W, next.sigma, std::llround(next.t_valid * 1e6), std::llround(next.t_available * 1e6));
      held = next.p_W;
      have_held = true;
      next = sim.Next();
    }
    if (t < 10 || !have_held) continue;
    const Vec3 truth = sim.Truth(t);
    const RootFilter::Out o = f.At(now);
    const double ef = std::hypot(o.p_W.x - truth.x, o.p_W.y - truth.y);
    const double er = std::hypot(held.x - truth.x, held.y - truth.y);
    if (t >= 140 && t < 180) {
      r.t.push_back(t);
      r.e_raw.push_back(er);
      r.e_smooth.push_back(ef);
    }
    if (t >= kOutage0 && t < kOutage1) {
      r.outage_max_err = std::max(r.outage_max_err, ef);
      if (std::fabs(t - (kOutage0 + 5)) < kDt / 2) r.state_at_5s = Name(o.state);
      r.outage_end_err = ef;
      continue;
    }
    if (t >= kOutage1 && r.recovery_s < 0) {
      if (ef < 3 * sigma && o.state == RootState::kFix) r.recovery_s = t - kOutage1;
      continue;
    }
    e_raw += er * er;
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
  std::string plot;
  mocap::FlagParser flags("mocap-bench-root",
                          "Root position error on the FixSimulator's 300 s walk (1.4 m/s, 30 m circle, stop-and-go),\n"
                          "horizontal RMS of the newest fix held vs the smoothed root, and a 10 s outage at 150 s.");
  flags.AddCustom("seed", 0, "N", "the simulator's seed (default 1)",
                  [&](const std::string& v) { seed = mocap::IntegerOrThrow<uint64_t, mocap::FlagError>(v, "--seed"); });
  flags.AddString("plot", 0, &plot, "FILE.png", "draw the error over time");
  flags.AddExit(mocap::exit_code::kOk, "done");
  flags.AddExit(mocap::exit_code::kFailure, "the plot could not be written");
  flags.AddExit(mocap::exit_code::kUsage, "bad flags");
  if (!flags.ParseOrExit(argc, argv).empty()) {
    std::fprintf(stderr, "mocap-bench-root: takes no arguments (see --help)\n");
    return mocap::exit_code::kUsage;
  }
  struct Case {
    std::string name;
    FixSimulatorConfig c;
  };
  std::vector<Case> cases;
  auto add = [&](const std::string& name, const char* preset, double white, double slow, double rate, double latency) {
    FixSimulatorConfig c = FixSimulatorConfig::Preset(preset);
    c.sigma_h = white;
    c.correlated_h = slow;
    c.rate_hz = rate;
    c.latency_s = latency;
    c.seed = seed;
    cases.push_back({name, c});
  };
  add("DGPS 0.5 m white, 5 Hz, 100 ms", "dgps", 0.5, 0.0, 5, 0.1);
  add("DGPS 0.5 m white + 0.3 m slow, 5 Hz", "dgps", 0.5, 0.3, 5, 0.1);
  add("DGPS 0.5 m white, 1 Hz, 300 ms", "dgps", 0.5, 0.0, 1, 0.3);
  add("RTK 2 cm, 10 Hz, 50 ms", "rtk", 0.02, 0.0, 10, 0.05);
  add("RTK 2 cm + 5 mm slow, 20 Hz, 50 ms", "rtk", 0.02, 0.005, 20, 0.05);
  std::printf("%-38s | %9s %9s | %11s %11s %12s | %8s\n", "fixes", "raw RMS", "smoothed", "outage max", "at 10 s",
              "state at 5 s", "recovery");
  std::vector<render::Series> series;
  const cv::Scalar colors[] = {{200, 80, 0}, {0, 140, 0}, {160, 0, 160}, {0, 0, 220}, {0, 160, 220}};
  std::vector<cv::Mat> panels;
  for (size_t i = 0; i < cases.size(); ++i) {
    const Result r = Run(cases[i].c);
    std::printf("%-38s | %8.3fm %8.3fm | %10.2fm %10.2fm %12s | %7.2fs\n", cases[i].name.c_str(), r.raw_rms, r.smooth_rms,
                r.outage_max_err, r.outage_end_err, r.state_at_5s, r.recovery_s);
    if (i == 0 || i == 3) {
      render::PlotOptions o;
      o.title = cases[i].name + ": horizontal root error, outage 150-160 s shaded";
      o.x_label = "t (s)";
      o.y_label = "error (m)";
      o.shaded_x = {{kOutage0, kOutage1}};
      o.y_min = 0;
      o.y_max = i == 0 ? 3.0 : 0.3;
      panels.push_back(render::PlotSeries({{r.t, r.e_raw, {150, 150, 150}, "newest fix held", 1},
                                           {r.t, r.e_smooth, colors[i], "smoothed root", 2}},
                                          o, 900, 360));
    }
  }
  std::printf("outage: no fixes from 150 s to 160 s; the root extrapolates 2 s, then holds (the walker goes on),\n"
              "'lost' after 10 s; recovery: time after the fixes return until the error is below 3 sigma.\n");
  if (!plot.empty()) {
    if (!cv::imwrite(plot, render::Tile(panels, 1))) {
      std::fprintf(stderr, "mocap-bench-root: cannot write %s\n", plot.c_str());
      return 1;
    }
    std::printf("plot: %s\n", plot.c_str());
  }
  return 0;
}
