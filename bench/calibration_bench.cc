// Calibration accuracy against the simulator: the guided procedure over a simulated session for N
// boards with drawn low-cost MEMS errors; prints per board the residual errors after calibration.
//   mocap-bench-calibration [BOARDS] [--paper]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "mocap/common/flags.h"
#include "mocap/sensor/calibration_procedure.h"
#include "mocap/sensor/motion.h"
#include "mocap/sensor/simulator.h"

using namespace mocap;
using namespace mocap::sensor;

namespace {
constexpr double kDeg = M_PI / 180.0;

// Largest |(matrix * C) - I| element: residual scale and misalignment.
double ResidualScale(const TriadCalibration& cal, const Mat3& C) {
  const Mat3 P = cal.matrix * C;
  double worst = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::fabs(P.m[r][c] - (r == c ? 1.0 : 0.0)));
  return worst;
}
}  // namespace

int main(int argc, char** argv) {
  int boards = 10;
  bool paper = false;
  mocap::FlagParser flags("mocap-bench-calibration",
                          "Runs the guided calibration over a simulated session for BOARDS (default 10, at most\n"
                          "1000) low-cost MEMS boards (errors drawn per board) and prints the residual errors.");
  flags.SetUsage("mocap-bench-calibration [--paper] [BOARDS]");
  flags.AddBool("paper", 0, &paper, "use the paper's per-axis fits");
  flags.AddExit(mocap::exit_code::kOk, "done");
  flags.AddExit(mocap::exit_code::kUsage, "bad flags");
  const auto pos = flags.ParseOrExit(argc, argv);
  try {
    if (pos.size() > 1) throw mocap::FlagError("at most one BOARDS");
    if (!pos.empty()) boards = mocap::IntegerOrThrow<int, mocap::FlagError>(pos[0], "BOARDS");
    if (boards < 1 || boards > 1000) throw mocap::FlagError("BOARDS: 1..1000");
  } catch (const mocap::FlagError& e) {
    std::fprintf(stderr, "mocap-bench-calibration: %s\n", e.what());
    return mocap::exit_code::kUsage;
  }
  const auto session = SegmentedMotion::CalibrationSession();
  std::printf("calibration against the simulator (%s fits), %d boards, %.0f s session at 100 Hz\n",
              paper ? "paper's per-axis" : "full", boards, session.duration());
  std::printf("%5s | %12s %12s | %12s %12s %12s | %10s %10s | %7s\n", "board", "gyro off", "gyro scale",
              "acc off", "acc off", "acc scale", "mag err", "dip err", "verdict");
  std::printf("%5s | %12s %12s | %12s %12s %12s | %10s %10s | %7s\n", "", "deg/s", "% max", "m/s^2", "% range",
              "% max", "% |B|", "deg", "");
  double worst[7] = {0, 0, 0, 0, 0, 0, 0};
  for (int b = 1; b <= boards; ++b) {
    SimulatorConfig cfg;
    cfg.errors = ErrorModel::LowCostMems(b);
    cfg.errors.gyro.bias_walk = 0;
    cfg.seed = 1000 + b;
    MargSimulator sim(session, cfg);
    ProcedureOptions opt;
    opt.lsb = cfg.errors.lsb;
    opt.accel_full_matrix = !paper;
    opt.mag_ellipsoid = !paper;
    opt.field_strength_uT = cfg.site.strength_uT;
    CalibrationProcedure p(opt);
    p.Start();
    for (long i = 0; !p.finished() && !p.failed() && i < 100 * (session.duration() + 5); ++i)
      p.Feed(i / 100.0, sim.Sample(i / 100.0, 100));
    if (!p.finished()) {
      std::printf("%5d | calibration failed\n", b);
      continue;
    }
    const Calibration& c = p.result();
    const auto& e = cfg.errors;
    // Magnetometer: noise-free readings of the same board over the tumble, against the truth.
    SimulatorConfig quiet = cfg;
    quiet.errors.mag.noise_density = 0;
    MargSimulator qs(session, quiet);
    double mag_err = 0;
    for (double t = 100; t < 150; t += 0.05) {
      const RawSample r = qs.Sample(t, 100);
      mag_err = std::max(mag_err, Norm(c.mag.Apply(r.mag) - qs.TruthAt(t).field) / cfg.site.strength_uT);
    }
    const double v[7] = {Norm(c.gyro.offset - e.gyro.offset) / kDeg, 100 * ResidualScale(c.gyro, e.gyro.Sensitivity()),
                         Norm(c.accel.offset - e.accel.offset), 100 * Norm(c.accel.offset - e.accel.offset) / e.accel.range,
                         100 * ResidualScale(c.accel, e.accel.Sensitivity()), 100 * mag_err,
                         std::fabs(c.field_dip_deg - cfg.site.dip_deg)};
    for (int k = 0; k < 7; ++k) worst[k] = std::max(worst[k], v[k]);
    std::printf("%5d | %12.4f %12.3f | %12.4f %12.4f %12.3f | %10.3f %10.3f | %7s\n", b, v[0], v[1], v[2], v[3], v[4],
                v[5], v[6], c.quality.at("verdict").c_str());
  }
  std::printf("%5s | %12.4f %12.3f | %12.4f %12.4f %12.3f | %10.3f %10.3f |\n", "worst", worst[0], worst[1], worst[2],
              worst[3], worst[4], worst[5], worst[6]);
  std::printf("required: offsets within 1%% of range, scales within 0.5%%\n");
  return 0;
}
