#include "mocap/simulation/stress_suite.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "mocap/sensor/calibration_procedure.h"
#include "mocap/sensor/motion.h"

namespace mocap::simulation {

using namespace mocap::sensor;

namespace {

struct Condition {
  const char* name;
  const char* text;
};

const Condition kConditions[] = {
    {"slow", "turned slowly (40 deg/s RMS) and carried a little, with pauses"},
    {"rest", "long rests (60 s) between short turns, 300 s in all: bias and heading drift"},
    {"fast_rotation", "900 deg/s RMS up to 2 Hz: peaks near the gyro's 2000 deg/s range"},
    {"translation", "shaken: 0.1-0.15 m at up to 2.5 Hz (~1 g RMS) while turning slowly (20 deg/s)"},
    {"vibration", "moving, on a mount vibrating at 20-80 Hz with 0.5-3 g"},
    {"tapping", "moving, tapped or knocked (5-30 g, 5-15 ms) every 0.5-3 s"},
    {"magnet_attached", "moving with a magnet attached 1-10 cm away for 20-35 % of the motion"},
    {"magnet_nearby", "moving in place near a magnet put on the table 4-10 cm away for 25-45 % of the motion"},
    {"magnet_passing", "a magnet carried past at 0.3-1 m/s, closest 2-10 cm, every 8-15 s"},
    {"ferrous", "carried (0.3 m RMS) among four steel objects (induced 5-30 A m^2, 0.2-0.4 m in radius), the path 5+ cm outside them"},
    {"gradient", "carried 1-1.5 m across a site whose field turns 11-30 deg across the workspace"},
    {"boards", "moving; boards with 5x the gyro bias walk, calibrated at another site (45 uT)"},
};

const Condition& Find(const std::string& c) {
  for (const auto& k : kConditions)
    if (c == k.name) return k;
  throw std::invalid_argument("unknown stress condition '" + c + "'");
}

Vec3 RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0, 1);
  for (;;) {
    const Vec3 v{n01(rng), n01(rng), n01(rng)};
    if (Norm(v) > 1e-6) return Normalized(v);
  }
}

}  // namespace

const std::vector<std::string>& StressConditions() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& k : kConditions) v.push_back(k.name);
    return v;
  }();
  return names;
}

std::string StressConditionText(const std::string& condition) { return Find(condition).text; }

Calibration CalibrateSimulatedBoard(const ErrorModel& errors, uint64_t seed, const SiteField& site) {
  const auto session = SegmentedMotion::CalibrationSession();
  SimulatorConfig cfg;
  cfg.errors = errors;
  cfg.seed = seed;
  cfg.site = site;
  MargSimulator sim(session, cfg);
  ProcedureOptions opt;
  opt.lsb = errors.lsb;
  opt.field_strength_uT = site.strength_uT;
  CalibrationProcedure p(opt);
  p.Start();
  constexpr double kRate = 100.0;
  for (long i = 0; !p.finished() && !p.failed() && i < kRate * (session.duration() + 5); ++i)
    p.Feed(i / kRate, sim.Sample(i / kRate, kRate));
  if (!p.finished()) throw std::runtime_error("the calibration procedure failed on a simulated board");
  return p.result();
}

StressRecording MakeStressRecording(const std::string& condition, int index, double duration_scale) {
  Find(condition);
  if (index < 0) throw std::invalid_argument("stress trial index must be >= 0");
  if (!(duration_scale > 0)) throw std::invalid_argument("stress duration scale must be > 0");
  int ci = 0;
  while (condition != kConditions[ci].name) ++ci;
  const uint64_t seed = 1000003ull * (ci + 1) + 7919ull * index + 17;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0, 1);
  auto uni = [&](double a, double b) { return a + (b - a) * u01(rng); };

  StressRecording rec;
  rec.name = condition + "_" + std::to_string(index);
  rec.condition = condition;
  rec.rate_hz = 200;

  RandomMotion::Options mo;
  mo.seed = seed + 1;
  mo.rest_start = 10;
  mo.duration = 120;
  mo.rate_rms_dps = 80;
  mo.rate_band_hz = 1.5;
  mo.translation_m = 0.05;
  mo.translation_band_hz = 1.0;
  mo.pause_every = uni(15, 30);
  mo.pause_length = uni(2, 5);
  // A random starting orientation: any heading, tilted up to 60 deg.
  {
    const double yaw = uni(-M_PI, M_PI), tilt = uni(0, M_PI / 3), dir = uni(-M_PI, M_PI);
    mo.q0 = FromRotationVector({0, 0, yaw}) * FromRotationVector(tilt * Vec3{std::cos(dir), std::sin(dir), 0});
  }
  if (condition == "rest") mo.duration = 300;
  // The motion's length L (scaled); every disturbance's window is placed in it by fraction.
  const double L = duration_scale * (mo.duration - mo.rest_start);
  mo.duration = mo.rest_start + L;
  const double t_move = mo.rest_start;
  SimulatorConfig sc;
  sc.seed = seed + 2;
  sc.errors = ErrorModel::LowCostMems(seed + 3);
  {
    // The board's g-sensitivity: each element drawn with sigma 0.1 / sqrt(3) deg/s/g, so a gyro
    // axis answers a 1 g specific force by ~0.1 deg/s in RMS over its directions (the MPU-9250's
    // and BMI160's typical "linear acceleration sensitivity"). Without it the calibrated
    // simulated gyro drifted 0.05-0.4 deg in two minutes alone (6D heading, offset removed),
    // where BROAD's real gyros drift 2.5-2.8 deg in theirs (mocap-filter-eval, 6D h.al).
    // Its own generator: the draws of everything else are as before.
    std::mt19937_64 grng(seed * 7919 + 17);
    std::normal_distribution<double> gn(0, 1);
    const double sigma = 0.1 / std::sqrt(3.0) * M_PI / 180.0 / 9.80665;  // rad/s per m/s^2
    for (auto& row : sc.errors.gyro_g_sensitivity.m)
      for (double& v : row) v = sigma * gn(grng);
  }
  sc.site.strength_uT = uni(40, 60);
  sc.site.dip_deg = uni(50, 72);
  sc.site.declination_deg = 0;  // the truth's north is magnetic north at the origin (as BROAD's frame)
  SiteField cal_site = sc.site;
  char d[256] = "";

  if (condition == "slow") {
    mo.rate_rms_dps = 40;
    mo.rate_band_hz = 0.5;
  } else if (condition == "rest") {
    mo.rate_rms_dps = 60;
    mo.rate_band_hz = 0.5;
    mo.pause_every = uni(4, 8);
    mo.pause_length = 60;
  } else if (condition == "fast_rotation") {
    mo.rate_rms_dps = 900;
    mo.rate_band_hz = 2.0;
  } else if (condition == "translation") {
    mo.rate_rms_dps = 20;
    mo.rate_band_hz = 0.5;
    mo.translation_m = uni(0.10, 0.15);
    mo.translation_band_hz = 2.5;
    std::snprintf(d, sizeof d, "%.2f m RMS", mo.translation_m);
  } else if (condition == "vibration") {
    const double f = uni(20, 80), g = uni(0.5, 3);
    sc.vibrations.push_back({t_move + 0.05 * L, t_move + 0.95 * L, f, g * kGravity * RandomUnit(rng)});
    std::snprintf(d, sizeof d, "%.0f Hz, %.1f g", f, g);
  } else if (condition == "tapping") {
    for (double t = mo.rest_start + uni(0.5, 3); t < mo.duration; t += uni(0.5, 3))
      sc.taps.push_back({t, uni(0.005, 0.015), RandomUnit(rng), uni(5, 30) * kGravity});
    std::snprintf(d, sizeof d, "%zu taps", sc.taps.size());
  } else if (condition == "magnet_attached") {
    const double r = uni(0.01, 0.10), m = uni(0.05, 0.5), t0 = t_move + uni(0.1, 0.35) * L;
    MagneticDipole dp;
    dp.attached = true;
    dp.p_W = r * RandomUnit(rng);
    dp.moment = m * RandomUnit(rng);
    dp.t0 = t0;
    dp.t1 = t0 + uni(0.2, 0.35) * L;
    sc.dipoles.push_back(dp);
    std::snprintf(d, sizeof d, "%.1f cm, %.2f A m^2 (%.0f uT), %.0f-%.0f s", 100 * r, m,
                  Norm(MagneticDipole::FieldAt(dp.moment, dp.p_W)), dp.t0, dp.t1);
  } else if (condition == "magnet_nearby") {
    const double r = uni(0.04, 0.10), m = uni(0.1, 0.5), t0 = t_move + uni(0.1, 0.35) * L;
    MagneticDipole dp;
    dp.p_W = mo.start_W + r * RandomUnit(rng);
    dp.moment = m * RandomUnit(rng);
    dp.t0 = t0;
    dp.t1 = t0 + uni(0.25, 0.45) * L;
    sc.dipoles.push_back(dp);
    mo.translation_m = 0.02;  // moved about in place, near the magnet
    std::snprintf(d, sizeof d, "%.1f cm, %.2f A m^2, %.0f-%.0f s", 100 * r, m, dp.t0, dp.t1);
  } else if (condition == "magnet_passing") {
    const double m = uni(0.1, 0.5);
    for (double t = mo.rest_start + uni(5, 10); t < mo.duration; t += uni(8, 15)) {
      const double v = uni(0.3, 1.0), closest = uni(0.02, 0.10), span = 1.0;
      const Vec3 dir = RandomUnit(rng);
      Vec3 side = Normalized(Cross(dir, RandomUnit(rng)));
      MagneticDipole dp;
      dp.moment = m * RandomUnit(rng);
      dp.velocity_W = v * dir;
      dp.p_W = mo.start_W + closest * side - span * dir;  // passes closest at t0 + span / v
      dp.t0 = t;
      dp.t1 = t + 2 * span / v;
      sc.dipoles.push_back(dp);
    }
    mo.translation_m = 0.0;
    std::snprintf(d, sizeof d, "%zu passes, %.2f A m^2", sc.dipoles.size(), m);
  } else if (condition == "ferrous") {
    mo.translation_m = 0.3;
    mo.translation_band_hz = 0.2;
    const Vec3 b = Normalized(sc.site.FieldNed());
    // A point dipole stands for the steel only outside it. A highly permeable sphere of radius R
    // in a field B0 carries m = 4 pi R^3 B0 / mu0, so an object of moment m is R = cbrt(m 1e-7 / B0)
    // across (5-30 A m^2 in 50 uT: 0.22-0.39 m); each is placed (drawn again, 5 cm farther out
    // each time) so that the path stays at least 5 cm outside it.
    const RandomMotion path(mo);
    std::vector<Vec3> track;
    for (double t = 0; t < mo.duration; t += 0.05) track.push_back(path.At(t).p_W);
    const double b0_T = sc.site.strength_uT * 1e-6;
    double nearest = 1e300;
    for (int k = 0; k < 4; ++k) {
      MagneticDipole dp;
      const double m = uni(5, 30), radius = std::cbrt(m * 1e-7 / b0_T);
      double clearance = -1;
      for (int attempt = 0; clearance < 0.05; ++attempt) {
        const double dist = uni(0.5, 1.5) + 0.05 * attempt, az = uni(-M_PI, M_PI);
        dp.p_W = mo.start_W + Vec3{dist * std::cos(az), dist * std::sin(az), uni(-0.5, 0.8)};
        clearance = 1e300;
        for (const Vec3& x : track) clearance = std::min(clearance, Norm(x - dp.p_W) - radius);
      }
      nearest = std::min(nearest, clearance);
      dp.moment = m * b;  // magnetised by the earth's field
      sc.dipoles.push_back(dp);
    }
    std::snprintf(d, sizeof d, "4 objects, the path %.0f cm from the nearest", 100 * nearest);
  } else if (condition == "gradient") {
    const double span = uni(11, 30);                  // deg across the workspace
    mo.translation_m = uni(0.5, 0.75);                // RMS per axis: +-2 sigma ~ 2-3 m
    mo.translation_band_hz = 0.15;
    sc.site.twist_deg_per_m = span / (4 * mo.translation_m);
    const double az = uni(-M_PI, M_PI);
    sc.site.twist_axis_W = {std::cos(az), std::sin(az), 0};
    std::snprintf(d, sizeof d, "%.1f deg/m (%.0f deg over +-2 sigma of the path)", sc.site.twist_deg_per_m, span);
  } else if (condition == "boards") {
    sc.errors.gyro.bias_walk *= 5;
    cal_site.strength_uT = 45;
    cal_site.dip_deg = sc.site.dip_deg - 5;
  }
  rec.description = d;

  const Calibration cal = CalibrateSimulatedBoard(sc.errors, seed + 4, cal_site);
  const RandomMotion motion(mo);
  MargSimulator sim(motion, sc);
  const long n = std::lround(mo.duration * rec.rate_hz);
  rec.t.reserve(n);
  for (long k = 0; k < n; ++k) {
    const double t = k / rec.rate_hz;
    // A set/reset pulse every second, as boards with a flipping (AMR) magnetometer pulse it: a
    // field above the flip threshold (a magnet within a few cm) inverts it until the next pulse.
    if (k % std::lround(rec.rate_hz) == 0) sim.SetReset();
    const RawSample r = sim.Sample(t, rec.rate_hz);
    rec.t.push_back(t);
    rec.gyr.push_back(cal.gyro.Apply(r.gyro));
    rec.acc.push_back(cal.accel.Apply(r.accel));
    rec.mag.push_back(cal.mag.Apply(r.mag));
    rec.truth.push_back(sim.TruthAt(t).motion.q_WS);
    rec.movement.push_back(t >= mo.rest_start);
    rec.gyro_saturated += (r.flags & kRawGyroSaturated) != 0;
    rec.accel_saturated += (r.flags & kRawAccelSaturated) != 0;
    rec.mag_saturated += (r.flags & kRawMagSaturated) != 0;
  }
  return rec;
}

}  // namespace mocap::simulation
