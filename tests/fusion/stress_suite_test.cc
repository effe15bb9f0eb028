// The stress suite (simulation/stress_suite.h): the simulator's new physics, the suite's
// determinism, and a bound per condition class on mocap's attitude estimator (short trials).
#include <gtest/gtest.h>

#include <cmath>

#include "mocap/fusion/attitude_estimator.h"
#include "mocap/fusion/orientation_error.h"
#include "mocap/sensor/motion.h"
#include "mocap/sensor/simulator.h"
#include "mocap/simulation/stress_suite.h"

namespace mocap {
namespace {

using sensor::MagneticDipole;
using sensor::RandomMotion;

constexpr double kDeg = 180.0 / M_PI;

TEST(StressSimulator, DipoleFieldIsTheTextbookOne) {
  // On the axis: 2 k m / r^3; broadside: -k m / r^3 (k = mu0 / 4 pi = 0.1 uT m^3 / A m^2).
  const Vec3 m{0, 0, 1};
  const Vec3 axial = MagneticDipole::FieldAt(m, {0, 0, 0.1});
  EXPECT_NEAR(axial.z, 2 * 0.1 / 1e-3, 1e-9);
  EXPECT_NEAR(axial.x, 0, 1e-12);
  const Vec3 side = MagneticDipole::FieldAt(m, {0.05, 0, 0});
  EXPECT_NEAR(side.z, -0.1 / 1.25e-4, 1e-9);
  // 1/r^3: twice as far, an eighth.
  EXPECT_NEAR(Norm(MagneticDipole::FieldAt(m, {0, 0, 0.2})) * 8, Norm(axial), 1e-9);
}

TEST(StressSimulator, TwistTurnsTheFieldKeepingStrengthAndDip) {
  sensor::SiteField f;
  f.twist_deg_per_m = 10;
  f.twist_axis_W = {0, 1, 0};
  const Vec3 b0 = f.FieldNedAt({0, 0, 0}), b1 = f.FieldNedAt({5, 1.5, 0});  // 1.5 m along the axis
  EXPECT_NEAR(Norm(b0), Norm(b1), 1e-9);
  EXPECT_NEAR(b0.z, b1.z, 1e-9);
  const double turn = std::atan2(b1.y, b1.x) - std::atan2(b0.y, b0.x);
  EXPECT_NEAR(turn * kDeg, 15.0, 1e-9);
}

TEST(StressSimulator, RandomMotionIsConsistent) {
  RandomMotion::Options o;
  o.duration = 30;
  o.rest_start = 5;
  o.translation_m = 0.2;
  o.translation_band_hz = 2;
  o.pause_every = 8;
  o.seed = 3;
  const RandomMotion m(o);
  // Still at the start, at start_W.
  EXPECT_NEAR(Norm(m.At(2).w_S), 0, 1e-12);
  EXPECT_NEAR(Norm(m.At(2).p_W), 0, 1e-12);
  double max_a = 0, max_w = 0;
  for (double t = 5.55; t < 29; t += 0.37) {  // (not at an interval's end, where the acceleration steps)
    // The acceleration is the position's second derivative, the rate the orientation's derivative.
    const double h = 1e-3;
    const Vec3 a_num = (1 / (h * h)) * (m.At(t + h).p_W - 2.0 * m.At(t).p_W + m.At(t - h).p_W);
    const sensor::MotionState s = m.At(t);
    EXPECT_NEAR(Norm(a_num - s.a_W), 0, 2e-3 + 1e-3 * Norm(s.a_W)) << "t " << t;
    const Vec3 w_num = (1 / (2 * h)) * ToRotationVector(Conj(m.At(t - h).q_WS) * m.At(t + h).q_WS);
    EXPECT_NEAR(Norm(w_num - s.w_S), 0, 2e-3 * (1 + Norm(s.w_S))) << "t " << t;
    max_a = std::max(max_a, Norm(s.a_W));
    max_w = std::max(max_w, Norm(s.w_S));
  }
  EXPECT_GT(max_a, 2.0);   // it does translate
  EXPECT_GT(max_w, 0.5);   // and turn
}

TEST(StressSimulator, TapsHaveNoNetVelocityAndVibrationIsInTheSpecificForce) {
  sensor::StaticMotion still(Quat{1, 0, 0, 0});
  sensor::SimulatorConfig c;
  c.taps.push_back({1.0, 0.01, {1, 0, 0}, 100});
  c.vibrations.push_back({2.0, 3.0, 50, {0, 5, 0}});
  sensor::MargSimulator sim(still, c);
  double v = 0, peak = 0;
  for (double t = 0.99; t < 1.02; t += 1e-5) {
    const double a = sim.TruthAt(t).specific_force.x;
    v += a * 1e-5;
    peak = std::max(peak, a);
  }
  EXPECT_NEAR(v, 0, 1e-3);
  EXPECT_NEAR(peak, 100, 0.5);
  EXPECT_NEAR(sim.TruthAt(2.005).specific_force.y, 5, 1e-6);  // a quarter period of 50 Hz
  EXPECT_NEAR(sim.TruthAt(3.5).specific_force.y, 0, 1e-9);
}

// A knock of 5 ms sampled at 200 Hz: read as its mean over each sample interval, as an
// accelerometer behind its digital low-pass reads it. The samples' sum times the interval is the
// velocity the knock gave (none: a full period) whatever its phase against the sample clock,
// where instantaneous samples land anywhere on the sine; each sample is the force's numerical
// mean over its interval.
TEST(StressSimulator, TheAccelerometerReadsAKnockAsItsMeanOverTheSampleInterval) {
  sensor::StaticMotion still(Quat{1, 0, 0, 0});
  constexpr double kRate = 200, kDt = 1 / kRate;
  double worst_mean = 0, worst_instant = 0, peak_mean = 0;
  for (int phase = 0; phase < 10; ++phase) {
    sensor::SimulatorConfig c;
    c.errors = sensor::ErrorModel::Ideal();
    c.taps.push_back({1.0 + phase * 0.00037, 0.005, {1, 0, 0}, 120});
    c.vibrations.push_back({2.0, 2.1, 37, {0, 30, 0}});
    sensor::MargSimulator mean_sim(still, c);
    c.accel_interval_mean = false;
    sensor::MargSimulator instant_sim(still, c);
    const double lsb = c.errors.lsb.accel;
    double v_mean = 0, v_instant = 0;
    for (int k = 190; k < 215; ++k) {
      const double t = k * kDt;
      v_mean += mean_sim.Sample(t, kRate).accel[0] * lsb * kDt;
      v_instant += instant_sim.Sample(t, kRate).accel[0] * lsb * kDt;
      // The analytic mean against the force integrated numerically over the interval.
      double num = 0;
      for (int j = 0; j < 1000; ++j) num += mean_sim.ExtraForce(t - kDt + (j + 0.5) * kDt / 1000).x / 1000;
      EXPECT_NEAR(mean_sim.ExtraForceMean(t - kDt, t).x, num, 0.01) << "t " << t;
      peak_mean = std::max(peak_mean, std::abs(num));
    }
    worst_mean = std::max(worst_mean, std::abs(v_mean));
    worst_instant = std::max(worst_instant, std::abs(v_instant));
    // Over the vibration too (y), against a numerical mean.
    for (int k = 401; k < 420; ++k) {
      const double t = k * kDt;
      double num = 0;
      for (int j = 0; j < 1000; ++j) num += mean_sim.ExtraForce(t - kDt + (j + 0.5) * kDt / 1000).y / 1000;
      EXPECT_NEAR(mean_sim.Sample(t, kRate).accel[1] * lsb, num, 2 * lsb) << "t " << t;
    }
  }
  std::printf("velocity from a 5 ms knock at 200 Hz: interval mean %.4f, instantaneous %.4f m/s (worst of 10 phases)\n",
              worst_mean, worst_instant);
  EXPECT_LT(worst_mean, 0.002);        // the count's rounding only
  EXPECT_GT(worst_instant, 0.05);      // (0.19 m/s on either half period)
  EXPECT_GT(peak_mean, 30);            // the knock is seen (38 m/s^2 at most of its 120 peak)
  // An empty interval is the instant.
  sensor::SimulatorConfig one;
  one.taps.push_back({1.0, 0.005, {1, 0, 0}, 120});
  const sensor::MargSimulator knocked(still, one);
  EXPECT_EQ(knocked.ExtraForceMean(1.0012, 1.0012).x, knocked.ExtraForce(1.0012).x);
  EXPECT_GT(knocked.ExtraForce(1.0012).x, 50);
}

TEST(StressSimulator, GSensitivityAddsItsMatrixTimesTheSpecificForce) {
  // A level board at rest (specific force (0, 0, -g) in NED) and one on its side (+y up): the
  // gyro reads G f, f in the sensor frame, to a count.
  for (const Quat q : {Quat{1, 0, 0, 0}, FromRotationVector({M_PI / 2, 0, 0})}) {
    sensor::StaticMotion still(q);
    sensor::SimulatorConfig c;
    c.errors = sensor::ErrorModel::Ideal();
    c.errors.gyro_g_sensitivity = Mat3{{{0.001, 0, 0.01}, {0, 0, -0.005}, {0.002, 0.003, 0}}};
    sensor::MargSimulator sim(still, c);
    const Vec3 f = sim.TruthAt(1.0).specific_force;
    const Vec3 want = c.errors.gyro_g_sensitivity * f;
    const sensor::RawSample r = sim.Sample(1.0, 100);
    const double lsb = c.errors.lsb.gyro;
    EXPECT_NEAR(r.gyro[0] * lsb, want.x, lsb);
    EXPECT_NEAR(r.gyro[1] * lsb, want.y, lsb);
    EXPECT_NEAR(r.gyro[2] * lsb, want.z, lsb);
    EXPECT_GT(Norm(want), 0.02);  // not zero by accident
  }
}

TEST(StressSuite, RecordingsAreDeterministicAndDiffer) {
  const auto a = simulation::MakeStressRecording("gradient", 1, 0.1);
  const auto b = simulation::MakeStressRecording("gradient", 1, 0.1);
  const auto c = simulation::MakeStressRecording("gradient", 2, 0.1);
  ASSERT_EQ(a.t.size(), b.t.size());
  ASSERT_GT(a.t.size(), 2000u);
  for (size_t i = 0; i < a.t.size(); i += 97) {
    EXPECT_EQ(a.gyr[i].x, b.gyr[i].x);
    EXPECT_EQ(a.mag[i].z, b.mag[i].z);
  }
  EXPECT_NE(a.mag.back().x, c.mag.back().x);
  EXPECT_THROW(simulation::MakeStressRecording("no_such", 0), std::invalid_argument);
  EXPECT_EQ(simulation::StressConditions().size(), 12u);
}

struct Figures {
  double incl9, incl6, head9, head6;  // deg; headings with their constant offset removed
};

Figures RunBoth(const simulation::StressRecording& r) {
  std::vector<Quat> q9, q6;
  fusion::AttitudeEstimator f9, f6;
  const Vec3 nan3{NAN, NAN, NAN};
  for (size_t i = 0; i < r.t.size(); ++i) {
    const double dt = i ? r.t[i] - r.t[i - 1] : 0;
    f9.Update(r.gyr[i], r.acc[i], r.mag[i], dt);
    f6.Update(r.gyr[i], r.acc[i], nan3, dt);
    q9.push_back(f9.Orientation());
    q6.push_back(f6.Orientation());
  }
  const auto e9 = fusion::Rmse(fusion::HeadingAlignedErrors(q9, r.truth, r.movement), r.movement);
  const auto e6 = fusion::Rmse(fusion::HeadingAlignedErrors(q6, r.truth, r.movement), r.movement);
  return {e9.inclination * kDeg, e6.inclination * kDeg, e9.heading * kDeg, e6.heading * kDeg};
}

// Bounds per class on trial 0 at a quarter length (mocap-bench-stress -n 1 --scale 0.25 gives
// the figures; the bounds are about 1.5x them): inclination 9D, heading 9D (offset removed).
struct Bound {
  const char* condition;
  double incl, head;
};
class StressClass : public ::testing::TestWithParam<Bound> {};

TEST_P(StressClass, EstimatorStaysWithinItsBound) {
  const Bound b = GetParam();
  const auto r = simulation::MakeStressRecording(b.condition, 0, 0.25);
  const Figures f = RunBoth(r);
  std::printf("%s: inclination 9D %.3f 6D %.3f, heading (offset removed) 9D %.3f 6D %.3f deg\n", b.condition,
              f.incl9, f.incl6, f.head9, f.head6);
  EXPECT_LT(f.incl9, b.incl);
  EXPECT_LT(f.incl6, b.incl);
  EXPECT_LT(f.head9, b.head);
  EXPECT_GT(f.incl9, 0.005);  // a perfect score would mean the errors are not simulated
}

INSTANTIATE_TEST_SUITE_P(
    Conditions, StressClass,
    ::testing::Values(Bound{"slow", 0.18, 0.06}, Bound{"rest", 0.14, 0.15}, Bound{"fast_rotation", 0.54, 0.27},
                      Bound{"translation", 0.34, 0.14}, Bound{"vibration", 0.29, 0.28}, Bound{"tapping", 0.23, 0.16},
                      Bound{"magnet_attached", 0.26, 0.23}, Bound{"magnet_nearby", 0.26, 0.26},
                      Bound{"magnet_passing", 0.45, 1.25}, Bound{"ferrous", 0.62, 0.94}, Bound{"gradient", 1.35, 1.15},
                      Bound{"boards", 0.26, 0.39}),
    [](const ::testing::TestParamInfo<Bound>& i) { return std::string(i.param.condition); });

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// Carried through a field that turns 20 deg per metre, never still (a lab with steel in its floor):
// a heading that follows the field is 2.8x worse than the gyro's alone (6D). The field's
// consistency test (AttitudeParams::mag_consistency) lets the heading rest on the gyro instead.
struct TurningField {
  double h9, h6;
};
TurningField CarriedThroughATurningField(double mag_consistency) {
  sensor::RandomMotion::Options mo;
  mo.duration = 240;
  mo.rest_start = 1;
  mo.rate_rms_dps = 40;
  mo.rate_band_hz = 0.5;
  mo.translation_m = 0.6;
  mo.translation_band_hz = 0.1;
  mo.seed = 11;
  const sensor::RandomMotion motion(mo);
  sensor::SimulatorConfig sc;
  sc.errors = sensor::ErrorModel::LowCostMems(5);
  sc.site.declination_deg = 0;
  sc.site.twist_deg_per_m = 20;
  const auto cal = simulation::CalibrateSimulatedBoard(sc.errors, 6);
  sensor::MargSimulator sim(motion, sc);
  fusion::AttitudeParams p;
  p.mag_consistency = mag_consistency;
  fusion::AttitudeEstimator f9(p), f6(p);
  std::vector<Quat> q9, q6, truth;
  std::vector<bool> use;
  const Vec3 nan3{NAN, NAN, NAN};
  for (int k = 0; k < 240 * 100; ++k) {
    const double t = k / 100.0;
    const auto r = sim.Sample(t, 100);
    const Vec3 g = cal.gyro.Apply(r.gyro), a = cal.accel.Apply(r.accel);
    f9.Update(g, a, cal.mag.Apply(r.mag), k ? 0.01 : 0.0);
    f6.Update(g, a, nan3, k ? 0.01 : 0.0);
    q9.push_back(f9.Orientation());
    q6.push_back(f6.Orientation());
    truth.push_back(sim.TruthAt(t).motion.q_WS);
    use.push_back(t > 10);
  }
  return {fusion::Rmse(fusion::HeadingAlignedErrors(q9, truth, use), use).heading * kDeg,
          fusion::Rmse(fusion::HeadingAlignedErrors(q6, truth, use), use).heading * kDeg};
}

TEST(StressSuite, AFieldThatTurnsWithThePlaceDoesNotPullTheHeading) {
  const TurningField on = CarriedThroughATurningField(fusion::AttitudeParams{}.mag_consistency);
  const TurningField off = CarriedThroughATurningField(0.0);
  std::printf("heading, offset removed: 9D %.3f (without the consistency test %.3f), 6D %.3f deg\n", on.h9, off.h9, on.h6);
  EXPECT_GT(off.h9, 2.0 * on.h6);  // the field pulls a heading that trusts it
  EXPECT_LT(on.h9, 1.5 * on.h6);   // 1.02 against 0.79 here
  EXPECT_LT(on.h9, 0.6 * off.h9);
}

}  // namespace
}  // namespace mocap
