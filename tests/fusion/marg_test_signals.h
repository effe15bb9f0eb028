#pragma once
// Exact MARG readings of a rigid body on a known trajectory, for filter tests (analytic truth).
// NED world: gravity is +z (down); an accelerometer at rest reads the specific force (0, 0, -g)
// rotated into the body. The earth field has a dip below the horizon and points north.
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "mocap/common/quat.h"

namespace mocap::testing {

inline constexpr double kG = 9.81;
inline constexpr double kDeg = M_PI / 180.0;

/// Earth field in NED, unit magnitude times `strength`, dipping `dip_deg` below the horizon.
inline Vec3 EarthField(double dip_deg = 65.0, double strength = 50.0) {
  return strength * Vec3{std::cos(dip_deg * kDeg), 0.0, std::sin(dip_deg * kDeg)};
}

struct Sample {
  double t = 0;
  Vec3 gyr, acc, mag;
  Quat q_NB;  // truth
};

/// A trajectory: orientation q_NB(t), body rate w_B(t) consistent with it, and linear acceleration
/// of the sensor in NED a_N(t) (0 for a pure rotation).
struct Trajectory {
  std::function<Quat(double)> q;
  std::function<Vec3(double)> w_B;
  std::function<Vec3(double)> a_N = [](double) { return Vec3{}; };
};

/// Readings of a trajectory at time t. dt_hold: the gyro reports the mean rate over the last dt_hold
/// seconds (an integrating sensor), computed exactly from q(t - dt_hold) and q(t); 0 = instantaneous.
inline Sample Read(const Trajectory& tr, double t, Vec3 field_N, double dt_hold = 0.0) {
  Sample s;
  s.t = t;
  s.q_NB = tr.q(t);
  if (dt_hold > 0) {
    s.gyr = (1.0 / dt_hold) * ToRotationVector(Conj(tr.q(t - dt_hold)) * s.q_NB);
  } else {
    s.gyr = tr.w_B(t);
  }
  const Vec3 f_N = tr.a_N(t) - Vec3{0, 0, kG};  // specific force = a - g
  s.acc = RotateInverse(s.q_NB, f_N);
  s.mag = RotateInverse(s.q_NB, field_N);
  return s;
}

/// Constant orientation.
inline Trajectory Static(const Quat& q) {
  return {[q](double) { return q; }, [](double) { return Vec3{}; }};
}

/// Rotation about the fixed earth axis `axis_N` at `rate` rad/s, starting from q0.
inline Trajectory ConstantRate(const Quat& q0, Vec3 axis_N, double rate) {
  const Vec3 k = Normalized(axis_N);
  return {[=](double t) { return FromRotationVector(rate * t * k) * q0; },
          [=](double t) { return RotateInverse(FromRotationVector(rate * t * k) * q0, rate * k); }};
}

/// Sensor noise and bias, per sample, seeded.
struct Noise {
  double gyr_sigma = 0, acc_sigma = 0, mag_sigma = 0;  // per-sample standard deviations
  Vec3 gyr_bias;
  unsigned seed = 1;
};

/// Samples at `rate_hz` from t0 to t1 (inclusive of t0), with noise applied.
inline std::vector<Sample> Generate(const Trajectory& tr, double t0, double t1, double rate_hz,
                                    const Noise& noise = {}, Vec3 field_N = EarthField()) {
  std::mt19937 rng(noise.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto jitter = [&](double s) { return Vec3{s * n01(rng), s * n01(rng), s * n01(rng)}; };
  std::vector<Sample> out;
  const double dt = 1.0 / rate_hz;
  const long n = std::lround((t1 - t0) * rate_hz);
  for (long i = 0; i <= n; ++i) {
    Sample s = Read(tr, t0 + i * dt, field_N, dt);
    s.gyr += noise.gyr_bias + jitter(noise.gyr_sigma);
    s.acc += jitter(noise.acc_sigma);
    s.mag += jitter(noise.mag_sigma);
    out.push_back(s);
  }
  return out;
}

/// The 24 rotations of a cube (every axis-aligned attitude, pitch +-90 deg included).
inline std::vector<Quat> CubeRotations() {
  std::vector<Quat> out;
  const Vec3 dirs[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const Vec3& x : dirs)
    for (const Vec3& y : dirs) {
      if (std::fabs(Dot(x, y)) > 0.5) continue;
      const Vec3 z = Cross(x, y);
      Mat3 R;  // columns: body axes in NED
      for (int r = 0; r < 3; ++r) {
        R.m[r][0] = x[r];
        R.m[r][1] = y[r];
        R.m[r][2] = z[r];
      }
      out.push_back(FromRotationMatrix(R));
    }
  return out;
}

inline double AngleDeg(const Quat& a, const Quat& b) { return AngleBetween(a, b) / kDeg; }

}  // namespace mocap::testing
