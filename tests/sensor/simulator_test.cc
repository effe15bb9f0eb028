// The MARG simulator's statistics come out as configured; BVH motion; saturation; polarity flip.
#include <gtest/gtest.h>

#include <cmath>

#include "mocap/io/line_reader.h"
#include "mocap/sensor/bvh.h"
#include "mocap/sensor/mag_flip_detector.h"
#include "mocap/sensor/motion.h"
#include "mocap/sensor/simulator.h"

namespace mocap::sensor {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct Series {
  std::vector<Vec3> gyro, accel, mag;
};

Series Record(MargSimulator& sim, double seconds, double rate) {
  Series s;
  const CountScale lsb = sim.config().errors.lsb;
  const long n = std::lround(seconds * rate);
  for (long i = 0; i < n; ++i) {
    const RawSample r = sim.Sample(i / rate, rate);
    s.gyro.push_back({lsb.gyro * r.gyro[0], lsb.gyro * r.gyro[1], lsb.gyro * r.gyro[2]});
    s.accel.push_back({lsb.accel * r.accel[0], lsb.accel * r.accel[1], lsb.accel * r.accel[2]});
    s.mag.push_back({lsb.mag * r.mag[0], lsb.mag * r.mag[1], lsb.mag * r.mag[2]});
  }
  return s;
}

void MeanStd(const std::vector<Vec3>& v, int axis, double* mean, double* sd) {
  double s = 0, s2 = 0;
  for (const Vec3& x : v) s += x[axis];
  *mean = s / v.size();
  for (const Vec3& x : v) s2 += (x[axis] - *mean) * (x[axis] - *mean);
  *sd = std::sqrt(s2 / (v.size() - 1));
}

TEST(Simulator, StaticStatisticsMatchTheErrorModel) {
  // 200 s at 100 Hz = 20000 samples: the sample mean is within ~4 sigma/sqrt(n) of the offset and
  // the standard deviation within 4% of density*sqrt(rate/2) (its relative error is 1/sqrt(2n)
  // = 0.5%, plus quantisation: lsb^2/12 added to the variance). The bias walk is off here.
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(7);
  cfg.errors.gyro.bias_walk = 0;
  cfg.seed = 3;
  StaticMotion still(Quat::Identity());
  MargSimulator sim(still, cfg);
  const double rate = 100;
  const Series s = Record(sim, 200, rate);
  const auto& e = cfg.errors;
  for (int ax = 0; ax < 3; ++ax) {
    double m, sd;
    MeanStd(s.gyro, ax, &m, &sd);
    const double sigma = std::sqrt(std::pow(e.gyro.noise_density * std::sqrt(rate / 2), 2) +
                                   e.lsb.gyro * e.lsb.gyro / 12);
    EXPECT_NEAR(m, e.gyro.offset[ax], 4 * sigma / std::sqrt(20000.0) + e.lsb.gyro) << "gyro axis " << ax;
    EXPECT_NEAR(sd / sigma, 1.0, 0.04) << "gyro axis " << ax;
    MeanStd(s.accel, ax, &m, &sd);
    const double sa = std::sqrt(std::pow(e.accel.noise_density * std::sqrt(rate / 2), 2) +
                                e.lsb.accel * e.lsb.accel / 12);
    EXPECT_NEAR(sd / sa, 1.0, 0.04) << "accel axis " << ax;
  }
  // Accelerometer z at rest (identity: z down): (1 + scale_z) * (-g) + offset_z, plus misalignment
  // terms of the zero x and y components (none).
  double mz, sdz;
  MeanStd(s.accel, 2, &mz, &sdz);
  EXPECT_NEAR(mz, (1 + e.accel.scale.z) * -kGravity + e.accel.offset.z, 0.002);
}

TEST(Simulator, GyroScaleAndMisalignmentComeOutAsConfigured) {
  // Constant 200 deg/s about the sensor x axis: x reads (1 + s_x) w + offset, y and z the
  // misalignment terms m_xy, m_xz times (1 + s_x) w.
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(11);
  cfg.errors.gyro.bias_walk = 0;
  const double w = 200 * kDeg;
  ScriptedMotion spin(Quat::Identity(), {{100.0, {1, 0, 0}, w}});
  MargSimulator sim(spin, cfg);
  const Series s = Record(sim, 20, 100);
  const auto& g = cfg.errors.gyro;
  double m, sd;
  MeanStd(s.gyro, 0, &m, &sd);
  EXPECT_NEAR(m, (1 + g.scale.x) * w + g.offset.x, 1e-3 * w);
  MeanStd(s.gyro, 1, &m, &sd);
  EXPECT_NEAR(m, g.misalignment.x * (1 + g.scale.x) * w + g.offset.y, 1e-3 * w);
  MeanStd(s.gyro, 2, &m, &sd);
  EXPECT_NEAR(m, g.misalignment.y * (1 + g.scale.x) * w + g.offset.z, 1e-3 * w);
}

TEST(Simulator, BiasRandomWalkGrowsWithTheSquareRootOfTime) {
  // Across 40 seeds the bias change over 100 s has standard deviation bias_walk * sqrt(100 s).
  ErrorModel e = ErrorModel::Ideal();
  e.gyro.bias_walk = 0.01 * kDeg;
  double s2 = 0;
  const int seeds = 40;
  for (int k = 0; k < seeds; ++k) {
    ErrorGenerator gen(e, 100 + k);
    for (int i = 0; i <= 10000; ++i) gen.Read(i * 10000, {}, {0, 0, -kGravity}, {20, 0, 40}, 100);
    s2 += std::pow(gen.gyro_bias().x, 2);
  }
  const double sd = std::sqrt(s2 / seeds);
  EXPECT_NEAR(sd / (0.01 * kDeg * 10.0), 1.0, 0.35);  // 40 samples: the estimate is good to ~11%
}

TEST(Simulator, QuantisedToCountsAndSaturatesAtRange) {
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::Ideal();
  ScriptedMotion fast(Quat::Identity(), {{10.0, {0, 0, 1}, 2500 * kDeg}});  // beyond +-2000 deg/s
  MargSimulator sim(fast, cfg);
  const RawSample r = sim.Sample(1.0, 100);
  EXPECT_EQ(r.gyro[2], kCountMax);
  EXPECT_TRUE(r.flags & kRawGyroSaturated);
  StaticMotion still(Quat::Identity());
  MargSimulator sim2(still, cfg);
  const RawSample q = sim2.Sample(0, 100);
  EXPECT_FALSE(q.flags & kRawGyroSaturated);
  // -g on z at 2048 counts/g.
  EXPECT_EQ(q.accel[2], -2048);
}

TEST(Simulator, StrongFieldFlipsTheMagnetometerUntilSetReset) {
  // A 3500 uT upset (above the ~30 gauss of the paper's sensor) for 0.5 s: afterwards the reading is
  // the negated field; the detector sees it; the set/reset pulse restores it.
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::Ideal();
  cfg.disturbances.push_back({2.0, 2.5, {3500, 0, 0}, {}});
  StaticMotion still(FromEulerZYX({0.3, 0.1, -0.2}));
  MargSimulator sim(still, cfg);
  MagFlipDetector det(cfg.site.dip_deg);
  const CountScale lsb = cfg.errors.lsb;
  bool flipped_before = false, flipped_after = false;
  for (int i = 0; i < 600; ++i) {
    const double t = i / 100.0;
    if (i == 450) sim.SetReset();
    if (i == 450) det.Reset();
    const RawSample r = sim.Sample(t, 100);
    const Vec3 a{lsb.accel * r.accel[0], lsb.accel * r.accel[1], lsb.accel * r.accel[2]};
    const Vec3 m{lsb.mag * r.mag[0], lsb.mag * r.mag[1], lsb.mag * r.mag[2]};
    det.Update(a, m, 0.01);
    if (t > 0.5 && t < 1.9) flipped_before |= det.flipped();
    if (t > 4.3 && t < 4.5) {  // detected within 2 s of the upset (0.5 s filter + 1 s persistence)
      EXPECT_TRUE(det.flipped()) << "t=" << t;
      EXPECT_TRUE(sim.mag_flipped());
      const auto tr = sim.TruthAt(t);
      EXPECT_LT(Norm(m + tr.field), 1.0);  // reads -B
    }
    if (t > 5.0) flipped_after |= det.flipped();
  }
  EXPECT_FALSE(flipped_before);
  EXPECT_FALSE(flipped_after);
  EXPECT_FALSE(sim.mag_flipped());
}

TEST(Simulator, DisturbancesAddToTheField) {
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::Ideal();
  cfg.disturbances.push_back({1.0, 2.0, {0, 30, 0}, {}});
  cfg.disturbances.push_back({3.0, 4.0, {}, {10, 0, 0}});
  StaticMotion still(Quat::Identity());
  MargSimulator sim(still, cfg);
  const Vec3 B = cfg.site.FieldNed();
  EXPECT_LT(Norm(sim.TruthAt(0.5).field - B), 1e-9);
  EXPECT_LT(Norm(sim.TruthAt(1.5).field - (B + Vec3{0, 30, 0})), 1e-9);
  EXPECT_LT(Norm(sim.TruthAt(3.5).field - (B + Vec3{10, 0, 0})), 1e-9);
  // Site field: strength, dip and declination as configured.
  EXPECT_NEAR(Norm(B), 50.0, 1e-9);
  EXPECT_NEAR(std::asin(B.z / Norm(B)) / kDeg, 65.0, 1e-9);
  EXPECT_NEAR(std::atan2(B.y, B.x) / kDeg, 3.0, 1e-9);
}

TEST(Bvh, ParsesTheBundledClipAndStandsOnTheFloor) {
  const BvhClip clip = ParseBvh(io::ReadFile(MOCAP_SENSOR_DATA_DIR "/bvh/09_01.bvh"));
  EXPECT_EQ(clip.frames.size(), 149u);
  EXPECT_EQ(clip.num_channels, 96);
  EXPECT_NEAR(clip.frame_time, 1.0 / 120, 1e-6);
  const int head = clip.Find("Head_end"), toe = clip.Find("LeftToeBase_end"), hips = clip.Find("Hips");
  ASSERT_GE(head, 0);
  ASSERT_GE(toe, 0);
  const auto pose = ForwardKinematics(clip, 0);  // T-pose
  // NED: up is -z. Head top 1.45-1.6 m above the toes; hips ~0.95 m.
  EXPECT_NEAR(pose[toe].p_W.z - pose[head].p_W.z, 1.52, 0.08);
  EXPECT_NEAR(pose[toe].p_W.z - pose[hips].p_W.z, 0.95, 0.1);
  // Facing north: the left toe is west (-y) of the hips and its tip points north.
  EXPECT_LT(pose[clip.Find("LeftUpLeg")].p_W.y, pose[hips].p_W.y);
}

TEST(Bvh, MotionRatesAreConsistentWithTheOrientation) {
  const BvhClip clip = ParseBvh(io::ReadFile(MOCAP_SENSOR_DATA_DIR "/bvh/09_01.bvh"));
  const BvhMotion m(clip, clip.Find("LeftLeg"), {0, -0.2, 0});
  // Integrating the body rate reproduces the orientation across frames (run: up to ~15 rad/s).
  Quat q = m.At(0.1).q_WS;
  const double dt = 1e-4;
  for (double t = 0.1; t < 0.6; t += dt) q = Normalized(q * FromRotationVector(dt * m.At(t + 0.5 * dt).w_S));
  EXPECT_LT(AngleBetween(q, m.At(0.6).q_WS) / kDeg, 0.5);
  // Acceleration = second derivative of position (central difference).
  const double h = 1e-3, t = 0.3 + 0.4 / 120;  // inside a frame interval (a is piecewise linear)
  const Vec3 a_fd = (1.0 / (h * h)) * (m.At(t + h).p_W - 2.0 * m.At(t).p_W + m.At(t - h).p_W);
  EXPECT_LT(Norm(a_fd - m.At(t).a_W), 0.05 * Norm(a_fd) + 0.5);
  EXPECT_THROW(ParseBvh("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0\n"), std::runtime_error);
}

}  // namespace
}  // namespace mocap::sensor
