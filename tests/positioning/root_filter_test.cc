// The root smoother: noise reduction on a known track, outlier gate, outage and recovery, latency
// compensation, lever arm; the acceleration from velocity (velocity aiding).
#include "mocap/positioning/root_filter.h"
#include "mocap/positioning/root_acceleration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace mocap::positioning {
namespace {

Vec3 Track(double t) { return {1.4 * t, 0.3 * t, 0}; }  // walking north-north-east at 1.43 m/s

TEST(RootFilter, SmoothsDgpsNoiseOnAWalk) {
  // 5 Hz fixes with 0.5 m white noise per horizontal axis; evaluated at 100 Hz after 10 s. The raw
  // fix held until the next has RMS error sqrt(2 * 0.5^2 + lag^2) = 0.72 m; with the default
  // acceleration density the filter measured 0.42 m (0.39 m at 0.25 m^2/s^3, 0.51 m at 2).
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 0.5);
  RootFilter f;  // defaults
  Vec3 held;
  double e_raw = 0, e_f = 0;
  int m = 0;
  for (int k = 0; k <= 6000; ++k) {
    const int64_t t = 10000LL * k;
    const double ts = 1e-6 * t;
    if (k % 20 == 0) {
      held = Track(ts) + Vec3{n(rng), n(rng), 0};
      f.AddFix(held, {0.5, 0.5, 0.5}, t, t);
    }
    if (ts < 10) continue;
    const Vec3 truth = Track(ts);
    const RootFilter::Out o = f.At(t);
    EXPECT_EQ(o.state, RootState::kFix);
    e_raw += std::pow(Norm(held - truth), 2);
    e_f += std::pow(Norm(o.p_W - truth), 2);
    ++m;
  }
  e_raw = std::sqrt(e_raw / m);
  e_f = std::sqrt(e_f / m);
  EXPECT_LT(e_f, 0.65 * e_raw) << "raw " << e_raw << " filtered " << e_f;
  EXPECT_LT(e_f, 0.45);
  EXPECT_EQ(f.rejected(), 0);
}

TEST(RootFilter, DopplerVelocityHalvesTheErrorOnAWalkAroundACircle) {
  // The same 5 Hz, 0.5 m fixes on a 1.4 m/s walk around a 6 m circle, with and without the
  // receiver's velocity (0.05 m/s white). With it the filter needs the positions only for where,
  // not for how fast: measured 0.41 m without, 0.12 m with.
  auto circle = [](double t) { return Vec3{6 * std::cos(1.4 * t / 6), 6 * std::sin(1.4 * t / 6), 0}; };
  auto circle_v = [](double t) { return Vec3{-1.4 * std::sin(1.4 * t / 6), 1.4 * std::cos(1.4 * t / 6), 0}; };
  auto run = [&](bool doppler) {
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0, 0.5), nv(0, 0.05);
    RootFilter f;
    double e = 0;
    int m = 0;
    for (int k = 0; k <= 6000; ++k) {
      const int64_t t = 10000LL * k;
      const double ts = 1e-6 * t;
      if (k % 20 == 0) {
        const Vec3 z = circle(ts) + Vec3{n(rng), n(rng), 0};
        const Vec3 v = circle_v(ts) + Vec3{nv(rng), nv(rng), 0};
        if (doppler) f.AddFix(z, {0.5, 0.5, 0.5}, t, t, v, {0.08, 0.08, 0.12});
        else f.AddFix(z, {0.5, 0.5, 0.5}, t, t);
      }
      if (ts < 10) continue;
      e += std::pow(Norm(f.At(t).p_W - circle(ts)), 2);
      ++m;
    }
    return std::sqrt(e / m);
  };
  const double without = run(false), with = run(true);
  EXPECT_LT(with, 0.6 * without) << "without " << without << " with " << with;
  EXPECT_LT(with, 0.25);
  std::printf("root error on the circle: %.3f m without the velocity, %.3f m with it\n", without, with);
}

TEST(RootFilter, GateRejectsAnOutlier) {
  RootFilter f;
  for (int k = 0; k < 50; ++k) f.AddFix(Track(0.2 * k), {0.1, 0.1, 0.1}, 200000LL * k, 200000LL * k);
  const Vec3 before = f.At(200000LL * 49).p_W;
  EXPECT_FALSE(f.AddFix(Track(9.8) + Vec3{50, 0, 0}, {0.1, 0.1, 0.1}, 200000LL * 49 + 100000, 200000LL * 49 + 100000));
  EXPECT_EQ(f.rejected(), 1);
  EXPECT_LT(Norm(f.At(200000LL * 49).p_W - before), 1e-9);
}

TEST(RootFilter, OutageExtrapolatesThenHoldsThenIsLostAndRecovers) {
  RootFilter f;
  for (int k = 0; k <= 100; ++k) f.AddFix(Track(0.1 * k), {0.02, 0.02, 0.02}, 100000LL * k, 100000LL * k);
  const int64_t t0 = 10000000;  // last fix at 10 s
  EXPECT_EQ(f.At(t0 + 1000000).state, RootState::kFix);
  const RootFilter::Out a = f.At(t0 + 1800000);
  EXPECT_EQ(a.state, RootState::kExtrapolated);
  EXPECT_LT(Norm(a.p_W - Track(11.8)), 0.05);  // still extrapolating at the walking speed
  const RootFilter::Out b = f.At(t0 + 5000000), c = f.At(t0 + 8000000);
  EXPECT_LT(Norm(b.p_W - c.p_W), 1e-9);       // held after 2 s
  EXPECT_LT(Norm(b.p_W - Track(12.0)), 0.05);
  EXPECT_EQ(c.v_W.x, 0);
  EXPECT_EQ(f.At(t0 + 10500000).state, RootState::kLost);
  // Fixes come back 12 s later, elsewhere: the filter restarts there.
  EXPECT_TRUE(f.AddFix({100, 50, 0}, {0.02, 0.02, 0.02}, t0 + 12000000, t0 + 12000000));
  const RootFilter::Out d = f.At(t0 + 12000000);
  EXPECT_EQ(d.state, RootState::kFix);
  EXPECT_LT(Norm(d.p_W - Vec3{100, 50, 0}), 1e-9);
}

TEST(RootFilter, FixLatencyIsCompensated) {
  // RTK fixes at 10 Hz that arrive 0.3 s late (applied after newer ones would make the filter
  // lag by 0.3 s x 1.43 m/s = 0.43 m if treated as current).
  RootFilter f;
  for (int k = 0; k <= 300; ++k) {
    const int64_t t = 100000LL * k;
    f.AddFix(Track(1e-6 * t), {0.02, 0.02, 0.02}, t, t + 300000);
  }
  EXPECT_LT(Norm(f.At(30000000).p_W - Track(30.0)), 0.02);
}

TEST(RootFilter, LeverArm) {
  // Antenna on the head 0.1 m above its inboard end; head inboard 0.6 m above the root; upright.
  const Vec3 antenna{10, 20, -1.7};
  const Vec3 root = RootFromAntenna(antenna, {0, 0, -0.6}, Quat::Identity(), {0, 0, -0.1});
  EXPECT_NEAR(root.z, -1.0, 1e-12);
  // Leaning the head 90 deg forward (about east): the lever arm now points north.
  const Vec3 r2 = RootFromAntenna(antenna, {0, 0, -0.6}, FromAxisAngle({0, 1, 0}, -M_PI / 2), {0, 0, -0.1});
  EXPECT_NEAR(r2.x, 9.9, 1e-12);
  EXPECT_NEAR(r2.z, -1.1, 1e-12);
}

}  // namespace
}  // namespace mocap::positioning

namespace mocap::positioning {
namespace {

TEST(RootAcceleration, FollowsASpeedUpAndACurveFromNoisyDopplerVelocity) {
  // 5 Hz velocities with 0.05 m/s white noise (a DGPS receiver's Doppler velocity).
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 0.05);
  RootAcceleration ra;
  const int64_t t0 = 1'000'000'000;
  // 0-10 s: speeding up at 1 m/s^2 north; 10-30 s: a circle of 10 m at 3 m/s (0.9 m/s^2 inwards).
  double err_speedup = 0, err_curve = 0;
  int n_speedup = 0, n_curve = 0;
  for (int k = 0; k <= 150; ++k) {
    const double t = 0.2 * k;
    Vec3 v, a;
    if (t < 10) {
      v = {t, 0, 0};
      a = {1, 0, 0};
    } else {
      const double ang = 3.0 * (t - 10) / 10.0;  // rad
      v = {3 * std::cos(ang), 3 * std::sin(ang), 0};
      a = {-0.9 * std::sin(ang), 0.9 * std::cos(ang), 0};
    }
    const int64_t ut = t0 + static_cast<int64_t>(t * 1e6);
    ra.AddVelocity(v + Vec3{n(rng), n(rng), NAN}, ut);  // no vertical velocity: vertical acceleration 0
    const Vec3 e = ra.At(ut) - a;
    if (t > 1 && t < 10) err_speedup += Dot(e, e), ++n_speedup;
    if (t > 11) err_curve += Dot(e, e), ++n_curve;
    EXPECT_EQ(ra.At(ut).z, 0.0);
  }
  // The difference quotient of 0.05 m/s noise at 0.2 s, low-passed over 0.1 s: ~0.35 m/s^2 RMS
  // per axis; what the attitude filters see is that low-passed again over seconds.
  EXPECT_LT(std::sqrt(err_speedup / n_speedup), 0.6);
  EXPECT_LT(std::sqrt(err_curve / n_curve), 0.6);
  // Averaged over 2 s (as the filters do), the acceleration is right to ~0.1 m/s^2.
  RootAcceleration smooth({1.0, 1.5, 6.0});
  for (int k = 0; k <= 50; ++k) smooth.AddVelocity(Vec3{0.2 * k + n(rng), n(rng), 0}, t0 + k * 200000);
  EXPECT_NEAR(smooth.At(t0 + 50 * 200000).x, 1.0, 0.15);
  // No velocity for longer than max_gap: zero; an older velocity is ignored; an outlier is clamped.
  EXPECT_EQ(Norm(ra.At(t0 + static_cast<int64_t>(32.0 * 1e6))), 0.0);
  RootAcceleration c;
  c.AddVelocity({0, 0, 0}, t0);
  c.AddVelocity({100, 0, 0}, t0 + 200000);  // 500 m/s^2: a glitch
  EXPECT_LE(c.At(t0 + 200000).x, 6.0);
  c.AddVelocity({5, 0, 0}, t0 + 100000);    // older than the last
  EXPECT_EQ(c.velocities(), 2);
}

}  // namespace
}  // namespace mocap::positioning
