// Tests of the product attitude estimator against analytic truth (see marg_test_signals.h).
#include "mocap/fusion/attitude_estimator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "marg_test_signals.h"
#include "mocap/fusion/gauss_newton_filter.h"

namespace mocap::fusion {
namespace {

using testing::AngleDeg;
using testing::kDeg;
using testing::kG;

// Realistic low-cost MEMS noise at 100 Hz: gyro 0.01 deg/s/sqrt(Hz) -> 0.1 deg/s per sample,
// accelerometer 0.02 m/s^2, magnetometer 0.3 (of 50) per sample.
testing::Noise MemsNoise(unsigned seed, Vec3 bias_deg_s = {}) {
  testing::Noise n;
  n.gyr_sigma = 0.1 * kDeg;
  n.acc_sigma = 0.02;
  n.mag_sigma = 0.3;
  n.gyr_bias = kDeg * bias_deg_s;
  n.seed = seed;
  return n;
}

struct RunResult {
  std::vector<Quat> q;  // estimate after each sample (NED)
};

RunResult RunFilter(AttitudeEstimator* f, const std::vector<testing::Sample>& s, bool six_d = false) {
  RunResult r;
  for (size_t i = 0; i < s.size(); ++i) {
    const double dt = i ? s[i].t - s[i - 1].t : 0.0;
    f->Update(s[i].gyr, s[i].acc, six_d ? Vec3{NAN, NAN, NAN} : s[i].mag, dt);
    r.q.push_back(f->OrientationNed());
  }
  return r;
}

// Heading (rotation about the vertical) and inclination parts of the error, degrees.
void SplitError(const Quat& est, const Quat& ref, double* heading, double* inclination) {
  const Quat e = Canonical(Normalized(est * Conj(ref)));
  *heading = 2.0 * std::atan(std::fabs(e.z / e.w)) / kDeg;
  *inclination = 2.0 * std::acos(std::min(1.0, std::sqrt(e.w * e.w + e.z * e.z))) / kDeg;
}

TEST(AttitudeEstimator, StationaryConvergesInEveryCubeAttitude) {
  // 24 axis-aligned attitudes (pitch +-90 deg among them) plus tilted ones, with noise: after 20 s
  // the estimate is within 0.1 deg. Noise budget: acc 0.02/9.81 rad per sample averaged over the
  // ~2.5 s low-pass (250 samples) -> ~0.01 deg; heading from the field (dip 65 deg) over tau_mag.
  auto attitudes = testing::CubeRotations();
  ASSERT_EQ(attitudes.size(), 24u);
  attitudes.push_back(FromEulerZYX({30 * kDeg, 89.9 * kDeg, -20 * kDeg}));
  attitudes.push_back(FromEulerZYX({-120 * kDeg, -60 * kDeg, 170 * kDeg}));
  unsigned seed = 1;
  for (const Quat& q : attitudes) {
    AttitudeEstimator f;
    const auto s = testing::Generate(testing::Static(q), 0, 20, 100, MemsNoise(seed++));
    RunFilter(&f, s);
    EXPECT_LT(AngleDeg(f.OrientationNed(), q), 0.1) << "attitude " << q.w << "," << q.x << "," << q.y << "," << q.z;
  }
}

TEST(AttitudeEstimator, PitchNinetyIsTrackedThroughWithoutSingularity) {
  // Rotate about the east axis through pitch +90 and on to 180 and beyond: no Euler singularity.
  AttitudeEstimator f;
  const auto tr = testing::ConstantRate(Quat::Identity(), {0, 1, 0}, 30 * kDeg);
  const auto s = testing::Generate(tr, 0, 15, 100);
  const auto r = RunFilter(&f, s);
  double worst = 0;
  for (size_t i = 0; i < s.size(); ++i) worst = std::max(worst, AngleDeg(r.q[i], s[i].q_NB));
  EXPECT_LT(worst, 0.1);
}

TEST(AttitudeEstimator, ConstantRateRotationIsTracked) {
  // 90 deg/s about a skew axis for 20 s with realistic noise: error bounded by noise integration.
  AttitudeEstimator f;
  const auto tr = testing::ConstantRate(FromEulerZYX({0.3, 0.2, -0.4}), {1, -2, 0.5}, 90 * kDeg);
  const auto s = testing::Generate(tr, 0, 20, 200, MemsNoise(7));
  const auto r = RunFilter(&f, s);
  double worst = 0;
  for (size_t i = 200; i < s.size(); ++i) worst = std::max(worst, AngleDeg(r.q[i], s[i].q_NB));
  EXPECT_LT(worst, 1.0);
}

TEST(AttitudeEstimator, InjectedGyroBiasIsEstimatedAtRest) {
  const Vec3 bias_deg{0.8, -0.5, 0.3};
  AttitudeEstimator f;
  const auto s = testing::Generate(testing::Static(FromEulerZYX({1.0, 0.3, -0.2})), 0, 30, 100,
                                   MemsNoise(3, bias_deg));
  RunFilter(&f, s);
  // Noise of the estimate: 0.1 deg/s per sample averaged over >= 10 s at 100 Hz -> 0.003 deg/s.
  EXPECT_NEAR(f.bias().x / kDeg, bias_deg.x, 0.02);
  EXPECT_NEAR(f.bias().y / kDeg, bias_deg.y, 0.02);
  EXPECT_NEAR(f.bias().z / kDeg, bias_deg.z, 0.02);
  EXPECT_TRUE(f.rest());
}

// A sensor that does not turn, on a mount vibrating at 30 Hz with 1 g (a vehicle, a machine): at
// rest for its gyro bias, which it learns (the rest test reads the accelerometer through a 2 Hz
// low-pass; the raw deviation, 1 g, would never pass 0.5 m/s^2). Swayed at 1 Hz by 0.3 g (carried
// without turning) it is not at rest.
TEST(AttitudeEstimator, AVibratingMountThatDoesNotTurnIsAtRest) {
  const Vec3 bias_deg{0.6, -0.4, 0.5};
  const Quat q = FromEulerZYX({0.4, 0.2, -0.1});
  auto run = [&](double f_hz, double amp, double* rest_fraction) {
    testing::Trajectory tr = testing::Static(q);
    tr.a_N = [=](double t) {
      return Vec3{amp * std::sin(2 * M_PI * f_hz * t), 0.5 * amp * std::cos(2 * M_PI * f_hz * t), 0.3 * amp * std::sin(4 * M_PI * f_hz * t)};
    };
    const auto s = testing::Generate(tr, 0, 30, 200, MemsNoise(5, bias_deg));
    AttitudeEstimator f;
    int rest = 0, n = 0;
    for (size_t i = 0; i < s.size(); ++i) {
      f.Update(s[i].gyr, s[i].acc, s[i].mag, i ? s[i].t - s[i - 1].t : 0.0);
      if (s[i].t > 10) {
        ++n;
        rest += f.rest();
      }
    }
    *rest_fraction = static_cast<double>(rest) / n;
    return f.bias();
  };
  double vibrating = 0, swayed = 1;
  const Vec3 b = run(30, testing::kG, &vibrating);
  std::printf("at rest: vibrating 30 Hz 1 g %.2f of the time, swayed 1 Hz 0.3 g %.2f\n", vibrating,
              (run(1.0, 0.3 * testing::kG, &swayed), swayed));
  EXPECT_GT(vibrating, 0.9);
  EXPECT_NEAR(b.x / kDeg, bias_deg.x, 0.03);
  EXPECT_NEAR(b.y / kDeg, bias_deg.y, 0.03);
  EXPECT_NEAR(b.z / kDeg, bias_deg.z, 0.03);
  EXPECT_LT(swayed, 0.05);
}

TEST(AttitudeEstimator, TenMinutesAtRestWithBiasedGyroDriftLessThanATenthDegree) {
  // 9D and 6D; 0.5 deg/s bias (drift 300 deg over 10 min if uncorrected). Drift is measured from
  // 30 s (rest detected, bias and heading settled) to 600 s, against the truth in 9D and against the
  // estimate at 30 s in 6D (heading is free there); the inclination must stay within 0.1 deg.
  const Quat q = FromEulerZYX({-0.7, 0.1, 0.25});
  const auto s = testing::Generate(testing::Static(q), 0, 600, 100, MemsNoise(11, {0.5, -0.3, 0.4}));
  for (bool six_d : {false, true}) {
    AttitudeEstimator f;
    const auto r = RunFilter(&f, s, six_d);
    const Quat q30 = r.q[3000];
    double worst = 0;
    for (size_t i = 3000; i < r.q.size(); ++i) worst = std::max(worst, AngleDeg(r.q[i], six_d ? q30 : q));
    EXPECT_LT(worst, 0.1) << (six_d ? "6D" : "9D");
    double h, inc;
    SplitError(r.q.back(), q, &h, &inc);
    EXPECT_LT(inc, 0.1) << (six_d ? "6D" : "9D");
  }
}

// The seed paper's tilt-table test: 45 deg at 10 deg/s about each axis in turn (roll, pitch, yaw),
// three excursions per axis, 15-20 s rests. Returns the worst steady-state error (last 5 s of
// every rest), degrees.
double TiltTable(bool estimator, unsigned seed) {
  struct Seg {
    double t0, t1;
    Vec3 axis;
    double rate;
  };
  std::vector<Seg> segs;
  double t = 20;  // initial rest
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> rest(15, 20);
  for (const Vec3& ax : axes)
    for (int rep = 0; rep < 3; ++rep)
      for (double dir : {1.0, -1.0}) {
        segs.push_back({t, t + 4.5, ax, dir * 10 * kDeg});
        t += 4.5 + rest(rng);
      }
  const double t_end = t;
  const Quat q0 = FromEulerZYX({0.4, 0.0, 0.0});
  auto orientation = [&](double tt) {
    // Rotations about the table's own (body) axes, one after the other.
    Quat q = q0;
    for (const auto& sg : segs) {
      if (tt <= sg.t0) break;
      const double dtheta = sg.rate * (std::min(tt, sg.t1) - sg.t0);
      q = q * FromRotationVector(dtheta * sg.axis);
    }
    return q;
  };
  testing::Trajectory tr{orientation, [&](double tt) {
                           for (const auto& sg : segs)
                             if (tt > sg.t0 && tt <= sg.t1) return sg.rate * sg.axis;
                           return Vec3{};
                         }};
  const auto s = testing::Generate(tr, 0, t_end, 100, MemsNoise(seed, {0.3, -0.2, 0.25}));
  AttitudeEstimator est;
  GaussNewtonFilter gn;
  double worst = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const double dt = i ? s[i].t - s[i - 1].t : 0.0;
    Quat q;
    if (estimator) {
      est.Update(s[i].gyr, s[i].acc, s[i].mag, dt);
      q = est.OrientationNed();
    } else {
      gn.Update(s[i].gyr, s[i].acc, s[i].mag, dt);
      q = gn.OrientationNed();
    }
    // Steady state: the last 5 s before each movement and before the end.
    bool steady = s[i].t > t_end - 5;
    for (const auto& sg : segs) steady |= s[i].t > sg.t0 - 5 && s[i].t <= sg.t0 && sg.t0 > 20;
    if (steady) worst = std::max(worst, AngleDeg(q, s[i].q_NB));
  }
  return worst;
}

TEST(AttitudeEstimator, PaperTiltTableSteadyStateErrorBelowQuarterDegree) {
  // Paper: "within 1 degree of actual steady orientation". Required here: < 0.25 deg.
  EXPECT_LT(TiltTable(true, 5), 0.25);
}

TEST(AttitudeEstimator, SixDInclinationIsExactAndHeadingOnlyDriftsWithResidualBias) {
  // Motion in 6D: inclination stays accurate; heading changes only slowly (residual bias).
  const auto tr = testing::ConstantRate(FromEulerZYX({0.5, 0.2, 0.1}), {0.3, 1, 0.2}, 40 * kDeg);
  std::vector<testing::Sample> s = testing::Generate(testing::Static(tr.q(0)), 0, 20, 100, MemsNoise(21, {0.4, 0.2, -0.3}));
  auto moving = testing::Generate(tr, 0, 30, 100, MemsNoise(22, {0.4, 0.2, -0.3}));
  for (auto& m : moving) m.t += 20.01;
  s.insert(s.end(), moving.begin(), moving.end());
  AttitudeEstimator f;
  const auto r = RunFilter(&f, s, true);
  EXPECT_TRUE(f.flags() & kFlag6D);
  double worst_inc = 0, h0 = 0, inc = 0, h_end = 0;
  SplitError(r.q[1990], s[1990].q_NB, &h0, &inc);
  for (size_t i = 2000; i < s.size(); ++i) {
    double h;
    SplitError(r.q[i], s[i].q_NB, &h, &inc);
    worst_inc = std::max(worst_inc, inc);
    h_end = h;
  }
  EXPECT_LT(worst_inc, 0.5);
  // Residual bias after 20 s of rest ~0.003 deg/s -> < 0.2 deg over 30 s including noise.
  EXPECT_LT(std::fabs(h_end - h0), 0.5);
}

TEST(AttitudeEstimator, GSensitivityIsLearntFromRestsInSeveralOrientations) {
  // A gyro whose rate error is G f (0.1-0.2 deg/s per g, a MEMS datasheet's figure): rests of 6 s
  // in five orientations, each reached by a 90 deg turn, then 40 s of turning about a tilted axis
  // (the specific force sweeps the body). 6D, so only the gyro carries the heading.
  const double kPerG = kDeg / kG;  // rad/s per m/s^2 for 1 deg/s per g
  const Mat3 G{{{0.15, -0.1, 0.05}, {0.08, 0.2, -0.12}, {-0.05, 0.1, 0.18}}};  // deg/s per g
  std::vector<testing::Sample> s;
  Quat q = FromEulerZYX({0.3, 0.1, -0.2});
  const Vec3 axes[5] = {{1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 1, 1}, {0, 0, 1}};
  auto append = [&](const testing::Trajectory& tr, double len, unsigned seed) {
    auto seg = testing::Generate(tr, 0, len, 100, MemsNoise(seed));
    const double t0 = s.empty() ? 0.0 : s.back().t + 0.01;
    for (auto& m : seg) m.t += t0;
    s.insert(s.end(), seg.begin(), seg.end());
  };
  for (int k = 0; k < 5; ++k) {
    append(testing::Static(q), 6.0, 40 + k);
    const auto turn = testing::ConstantRate(q, axes[k], 60 * kDeg);
    append(turn, 1.5, 50 + k);
    q = turn.q(1.5);
  }
  const size_t moving_from = s.size();
  append(testing::ConstantRate(q, {1, 0.5, 0.8}, 25 * kDeg), 40.0, 60);
  for (auto& m : s) m.gyr += kPerG * (G * m.acc);
  auto drift = [&](bool gsens, double* g_err) {
    AttitudeParams p;
    p.gsens_estimation = gsens;
    AttitudeEstimator f(p);
    const auto r = RunFilter(&f, s, true);
    double e2 = 0, n2 = 0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        const double d = f.state().G.m[r][c] / kPerG - G.m[r][c];
        e2 += d * d;
        n2 += G.m[r][c] * G.m[r][c];
      }
    *g_err = std::sqrt(e2 / n2);
    double h0, h1, inc;
    SplitError(r.q[moving_from], s[moving_from].q_NB, &h0, &inc);
    SplitError(r.q.back(), s.back().q_NB, &h1, &inc);
    return std::fabs(h1 - h0);
  };
  double g_on, g_off;
  const double on = drift(true, &g_on), off = drift(false, &g_off);
  EXPECT_NEAR(g_off, 1.0, 1e-12);  // off: G stays zero
  EXPECT_LT(g_on, 0.35) << "relative error of the learnt G";
  std::printf("g-sensitivity: G relative error %.3f; 6D drift %.3f deg with, %.3f without\n", g_on, on, off);
  EXPECT_LT(on, 0.4 * off) << "6D heading drift over the 40 s turn: " << on << " deg with G, " << off << " without";
}

TEST(AttitudeEstimator, LinearAccelerationDoesNotTiltTheEstimate) {
  // Fixed attitude, the sensor shaken horizontally at 1 Hz with 5 m/s^2 amplitude (0.5 g).
  // A plain accelerometer tilt would swing +-27 deg; the estimate must stay within 0.5 deg.
  const Quat q = FromEulerZYX({0.2, 0.1, -0.1});
  testing::Trajectory tr = testing::Static(q);
  tr.a_N = [](double t) { return Vec3{5.0 * std::sin(2 * M_PI * t), 3.0 * std::cos(2 * M_PI * 1.3 * t), 0}; };
  const auto s = testing::Generate(tr, 0, 60, 100, MemsNoise(31));
  AttitudeEstimator f;
  GaussNewtonFilter paper;
  const auto r = RunFilter(&f, s);
  double worst = 0, worst_paper = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    paper.Update(s[i].gyr, s[i].acc, s[i].mag, i ? 0.01 : 0.0);
    if (s[i].t < 10) continue;
    double h, inc;
    SplitError(r.q[i], q, &h, &inc);
    worst = std::max(worst, inc);
    SplitError(paper.OrientationNed(), q, &h, &inc);
    worst_paper = std::max(worst_paper, inc);
  }
  EXPECT_LT(worst, 0.5);
  EXPECT_GT(worst_paper, 2.0) << "the paper's filter is expected to tilt with the acceleration";
}

TEST(AttitudeEstimator, VelocityAidingRemovesTheTiltOfASustainedAcceleration) {
  // Level, running a curve: a constant horizontal acceleration of 1.2 m/s^2 (3.6 m/s on a 10.8 m
  // radius) for 60 s. No filter can tell it from a tilt by its accelerometer: unaided, the estimate
  // settles at atan(1.2 / 9.81) = 7.0 deg. Given the acceleration (as from GNSS velocity), it
  // stays level; with an aiding 0.1 m/s^2 off, within atan(0.1 / 9.81) = 0.6 deg (+ noise).
  const Quat q = FromEulerZYX({0.7, 0, 0});
  testing::Trajectory tr = testing::Static(q);
  const Vec3 a{1.2 * std::cos(0.3), 1.2 * std::sin(0.3), 0};
  tr.a_N = [a](double) { return a; };
  const auto s = testing::Generate(tr, 0, 60, 100, MemsNoise(41));
  auto final_tilt = [&](Vec3 aiding) {
    AttitudeEstimator f;
    f.SetLinearAcceleration(aiding);
    const auto r = RunFilter(&f, s);
    double h, inc;
    SplitError(r.q.back(), q, &h, &inc);
    return inc;
  };
  const double unaided = final_tilt({0, 0, 0});
  EXPECT_NEAR(unaided, std::atan(1.2 / kG) / kDeg, 0.5);
  EXPECT_LT(final_tilt(a), 0.2);
  EXPECT_LT(final_tilt(a + Vec3{0.1, 0, 0}), std::atan(0.1 / kG) / kDeg + 0.2);
  // Zero aiding is no aiding, bit for bit (the BROAD figures do not move).
  AttitudeEstimator plain, zero;
  zero.SetLinearAcceleration({0, 0, 0});
  const auto rp = RunFilter(&plain, s), rz = RunFilter(&zero, s);
  EXPECT_EQ(std::memcmp(&rp.q.back(), &rz.q.back(), sizeof(Quat)), 0);
}

// Stands still for `rest` seconds (as for the reference pose), then turns slowly about the vertical.
std::vector<testing::Sample> RestThenTurn(double rest, double t_end, unsigned seed, Vec3 bias_deg) {
  const Quat q0 = FromEulerZYX({0.0, 0.15, 0.1});
  const double rate = 5 * kDeg;
  testing::Trajectory tr{[=](double t) { return FromAxisAngle({0, 0, 1}, rate * std::max(0.0, t - rest)) * q0; },
                         [=](double t) { return t <= rest ? Vec3{} : RotateInverse(q0, Vec3{0, 0, rate}); }};
  return testing::Generate(tr, 0, t_end, 100, MemsNoise(seed, bias_deg));
}

TEST(AttitudeEstimator, MagnetDoesNotPullTheHeadingAndHeadingRecoversAfterwards) {
  // 10 s still, then turning slowly; between 40 s and 70 s a magnet adds a field of 60% of the
  // earth's along a fixed direction. The heading stays within 1 deg during the disturbance (gyro
  // only: residual bias x 30 s) and is back within 0.5 deg 10 s after it ends.
  std::vector<testing::Sample> s = RestThenTurn(10, 100, 41, {0.2, 0.1, -0.2});
  const Vec3 magnet = 30.0 * Normalized(Vec3{0.2, 1.0, -0.3});
  for (auto& x : s)
    if (x.t >= 40 && x.t < 70) x.mag += RotateInverse(x.q_NB, magnet);
  AttitudeEstimator f;
  double worst_during = 0, worst_after = 0;
  bool flagged = false;
  for (size_t i = 0; i < s.size(); ++i) {
    f.Update(s[i].gyr, s[i].acc, s[i].mag, i ? 0.01 : 0.0);
    double h, inc;
    SplitError(f.OrientationNed(), s[i].q_NB, &h, &inc);
    if (s[i].t >= 40 && s[i].t < 70) worst_during = std::max(worst_during, h);
    if (s[i].t >= 80) worst_after = std::max(worst_after, h);
    if (s[i].t > 41 && s[i].t < 69) flagged |= f.mag_disturbed();
  }
  EXPECT_TRUE(flagged);
  EXPECT_LT(worst_during, 1.0);
  EXPECT_LT(worst_after, 0.5);
}

TEST(AttitudeEstimator, VerticalBiasIsLearnedFromTheHeadingWithoutRest) {
  // Never still: the accelerometer cannot see a bias about the vertical, the heading corrections
  // can. After 120 s of turning the vertical bias (0.3 deg/s) is known to within 0.1 deg/s and the
  // heading error is well below the bias x tau_mag (4.8 deg) a filter without it would keep.
  std::vector<testing::Sample> s = RestThenTurn(0, 120, 45, {0.0, 0.0, 0.3});
  AttitudeEstimator f;
  double h = 0, inc = 0;
  for (size_t i = 0; i < s.size(); ++i) f.Update(s[i].gyr, s[i].acc, s[i].mag, i ? 0.01 : 0.0);
  SplitError(f.OrientationNed(), s.back().q_NB, &h, &inc);
  // The body z axis is nearly vertical here: the bias about it is the vertical bias.
  EXPECT_NEAR(f.bias().z / kDeg, 0.3, 0.1);
  EXPECT_LT(h, 1.5);
}

TEST(AttitudeEstimator, PermanentlyChangedFieldBecomesTheNewReference) {
  // The wearer walks into a place where the field is 25% stronger and dips 8 deg less, for good.
  // The estimator must trust the new field again after mag_new_time of motion.
  AttitudeParams p;
  const auto tr = testing::ConstantRate(FromEulerZYX({0.0, 0.1, 0.0}), {0.2, 0.1, 1}, 30 * kDeg);
  std::vector<testing::Sample> s = testing::Generate(tr, 0, 80, 100, MemsNoise(43));
  const Vec3 new_field = testing::EarthField(57.0, 62.5);
  for (auto& x : s)
    if (x.t >= 20) x.mag = RotateInverse(x.q_NB, new_field) + (x.mag - RotateInverse(x.q_NB, testing::EarthField()));
  AttitudeEstimator f(p);
  bool disturbed_seen = false;
  for (size_t i = 0; i < s.size(); ++i) {
    f.Update(s[i].gyr, s[i].acc, s[i].mag, i ? 0.01 : 0.0);
    if (s[i].t > 21 && s[i].t < 30) disturbed_seen |= f.mag_disturbed();
  }
  EXPECT_TRUE(disturbed_seen);
  EXPECT_FALSE(f.mag_disturbed()) << "new field not accepted after " << p.mag_new_time << " s";
}

TEST(AttitudeEstimator, FastInitialisationFromTheFirstSamples) {
  // Start far from identity: the first sample alone gives the attitude (TRIAD), 1 s later within
  // 0.5 deg despite noise.
  const Quat q = FromEulerZYX({2.5, -0.9, 2.0});
  const auto s = testing::Generate(testing::Static(q), 0, 1, 100, MemsNoise(51));
  AttitudeEstimator f;
  f.Update(s[0].gyr, s[0].acc, s[0].mag, 0);
  EXPECT_LT(AngleDeg(f.OrientationNed(), q), 3.0);
  RunFilter(&f, s);
  EXPECT_LT(AngleDeg(f.OrientationNed(), q), 0.5);
}

TEST(AttitudeEstimator, VariableTimeStepsFromTimestamps) {
  // Jittered sampling (5-15 ms) of a 60 deg/s rotation: tracked as well as uniform sampling.
  const auto tr = testing::ConstantRate(Quat::Identity(), {1, 1, 0}, 60 * kDeg);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jit(0.005, 0.015);
  AttitudeEstimator f;
  double t = 0, prev = 0, worst = 0;
  for (int i = 0; t < 20; ++i) {
    const double dt = i ? jit(rng) : 0.0;
    t += dt;
    testing::Sample s = testing::Read(tr, t, testing::EarthField(), dt);
    f.Update(s.gyr, s.acc, s.mag, t - prev);
    prev = t;
    if (t > 1) worst = std::max(worst, AngleDeg(f.OrientationNed(), s.q_NB));
  }
  EXPECT_LT(worst, 0.1);
}

TEST(AttitudeEstimator, SaveRestoreEqualsContinuousRun) {
  // N samples in one go == N/2, copy the state into a fresh estimator, N/2 more (bit for bit).
  const auto tr = testing::ConstantRate(FromEulerZYX({0.3, 0.4, 0.5}), {1, 0.2, -0.3}, 50 * kDeg);
  const auto s = testing::Generate(tr, 0, 20, 100, MemsNoise(61, {0.3, 0.3, 0.3}));
  AttitudeEstimator a;
  RunFilter(&a, s);
  AttitudeEstimator b;
  const size_t half = s.size() / 2;
  for (size_t i = 0; i < half; ++i) b.Update(s[i].gyr, s[i].acc, s[i].mag, i ? s[i].t - s[i - 1].t : 0.0);
  const AttitudeState saved = b.state();
  AttitudeEstimator c;
  c.set_state(saved);
  for (size_t i = half; i < s.size(); ++i) c.Update(s[i].gyr, s[i].acc, s[i].mag, s[i].t - s[i - 1].t);
  const Quat qa = a.OrientationNed(), qc = c.OrientationNed();
  EXPECT_EQ(std::memcmp(&qa, &qc, sizeof qa), 0);
  EXPECT_EQ(a.bias().x, c.bias().x);
  EXPECT_EQ(a.bias().z, c.bias().z);
}

TEST(AttitudeEstimator, EnuOutputIsTheSameRotationInTheOtherFrame) {
  AttitudeParams p;
  p.frame = EarthFrame::kEnu;
  AttitudeEstimator enu(p);
  AttitudeEstimator ned;
  const Quat q = FromEulerZYX({0.8, -0.3, 0.6});
  const auto s = testing::Generate(testing::Static(q), 0, 5, 100);
  RunFilter(&enu, s);
  RunFilter(&ned, s);
  // Body z axis expressed in ENU equals NED's with x/y swapped and z negated.
  const Vec3 z_enu = Rotate(enu.Orientation(), {0, 0, 1});
  const Vec3 z_ned = Rotate(ned.Orientation(), {0, 0, 1});
  EXPECT_NEAR(z_enu.x, z_ned.y, 1e-9);
  EXPECT_NEAR(z_enu.y, z_ned.x, 1e-9);
  EXPECT_NEAR(z_enu.z, -z_ned.z, 1e-9);
  // At rest the specific force rotated into ENU points up.
  const Vec3 f_up = Rotate(enu.Orientation(), s.back().acc);
  EXPECT_NEAR(f_up.z / kG, 1.0, 1e-3);
}

TEST(AttitudeEstimator, BadSamplesAreSkippedAndFlagged) {
  AttitudeEstimator f;
  const auto s = testing::Generate(testing::Static(FromEulerZYX({0.1, 0.2, 0.3})), 0, 2, 100);
  RunFilter(&f, s);
  const Quat before = f.OrientationNed();
  f.Update({NAN, 0, 0}, s[0].acc, s[0].mag, 0.01);
  EXPECT_TRUE(f.flags() & kFlagSkipped);
  f.Update(s[0].gyr, {0, 0, 0}, s[0].mag, 0.01);
  EXPECT_TRUE(f.flags() & kFlagSkipped);
  f.Update(s[0].gyr, s[0].acc, s[0].mag, -0.01);
  EXPECT_TRUE(f.flags() & kFlagSkipped);
  EXPECT_EQ(f.state().skipped, 3);
  EXPECT_LT(AngleDeg(f.OrientationNed(), before), 1e-12);
  // A NaN magnetometer is 6D for that sample, not a skip.
  f.Update(s[0].gyr, s[0].acc, {NAN, 1, 1}, 0.01);
  EXPECT_FALSE(f.flags() & kFlagSkipped);
  EXPECT_TRUE(f.flags() & kFlag6D);
}

// One absurd value (a corrupt line that parsed) is rejected, not integrated: the run with it
// equals the run without it (the next sample integrates over the gap).
TEST(AttitudeEstimator, OutOfRangeSamplesAreRejectedNotIntegrated) {
  const auto tr = testing::ConstantRate(FromEulerZYX({0.2, 0.1, 0.3}), {1, 0, 1}, 0.5);
  const auto s = testing::Generate(tr, 0, 10, 100, MemsNoise(3));
  AttitudeEstimator clean, hit;
  for (size_t i = 0; i < s.size(); ++i) {
    const double dt = i ? s[i].t - s[i - 1].t : 0.0;
    clean.Update(s[i].gyr, s[i].acc, s[i].mag, dt);
  }
  double t_prev = NAN;
  int rejected = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    Vec3 g = s[i].gyr, a = s[i].acc, m = s[i].mag;
    if (i == 300) g.y = 1e200;
    if (i == 500) a.x = 1e6;
    if (i == 700) g.z = -80;  // 4580 deg/s
    if (i == 800) m = {1e200, 1e200, 1e200};  // overflows: 6D for that sample, not a skip
    hit.Update(g, a, m, std::isfinite(t_prev) ? s[i].t - t_prev : 0.0);
    if (hit.flags() & kFlagOutOfRange) {
      EXPECT_TRUE(hit.flags() & kFlagSkipped);
      ++rejected;
    } else {
      t_prev = s[i].t;
    }
    if (i == 800) {
      EXPECT_TRUE(hit.flags() & kFlag6D);
    }
    ASSERT_TRUE(std::isfinite(hit.OrientationNed().w)) << i;
  }
  EXPECT_EQ(rejected, 3);
  EXPECT_LT(AngleDeg(hit.OrientationNed(), clean.OrientationNed()), 0.05);
  EXPECT_LT(AngleDeg(hit.OrientationNed(), tr.q(s.back().t)), 1.0);
}

TEST(AttitudeEstimator, InvalidParametersAreRejectedByName) {
  AttitudeParams p;
  p.tau_acc = -1;
  try {
    AttitudeEstimator f(p);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tau_acc"), std::string::npos) << e.what();
  }
  p = {};
  p.mag_dip_th = 95;
  EXPECT_THROW(AttitudeEstimator{p}, std::invalid_argument);
}

}  // namespace
}  // namespace mocap::fusion
