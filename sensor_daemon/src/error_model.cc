#include "mocap/sensor/error_model.h"

#include <algorithm>
#include <cmath>

#include "mocap/common/units.h"

namespace mocap::sensor {
namespace {
constexpr double kDeg = M_PI / 180.0;
}  // namespace

Mat3 TriadErrors::Sensitivity() const {
  Mat3 C;
  const double s[3] = {1 + scale.x, 1 + scale.y, 1 + scale.z};
  const double m[3][3] = {{1, misalignment.x, misalignment.y},
                          {misalignment.x, 1, misalignment.z},
                          {misalignment.y, misalignment.z, 1}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) C.m[r][c] = m[r][c] * s[c];
  return C;
}

Mat3 ErrorModel::SoftIron() const {
  Mat3 W;
  W.m[0][0] = soft_iron_diag.x, W.m[1][1] = soft_iron_diag.y, W.m[2][2] = soft_iron_diag.z;
  W.m[0][1] = W.m[1][0] = soft_iron_off.x;
  W.m[0][2] = W.m[2][0] = soft_iron_off.y;
  W.m[1][2] = W.m[2][1] = soft_iron_off.z;
  return W;
}

ErrorModel::Inverse ErrorModel::ExactInverse() const {
  // gyro/accel: reading = C x + o. Magnetometer: reading = C_m (W B + h) + o_m.
  Inverse inv;
  inv.gyro = mocap::Inverse(gyro.Sensitivity());
  inv.gyro_offset = gyro.offset;
  inv.accel = mocap::Inverse(accel.Sensitivity());
  inv.accel_offset = accel.offset;
  const Mat3 Cm = mag.Sensitivity();
  inv.mag = mocap::Inverse(Cm * SoftIron());
  inv.mag_offset = Cm * hard_iron + mag.offset;
  return inv;
}

int32_t ToCounts(double value, double lsb, bool* saturated) {
  const double c = std::nearbyint(value / lsb);
  if (!(c >= kCountMin && c <= kCountMax)) {
    *saturated = true;
    return std::isnan(c) ? 0 : (c < 0 ? kCountMin : kCountMax);
  }
  return static_cast<int32_t>(c);
}

ErrorModel ErrorModel::Ideal() {
  ErrorModel m;
  m.gyro.range = 2000 * kDeg;
  m.accel.range = 16 * kGravity;
  m.mag.range = 4900;
  return m;
}

ErrorModel ErrorModel::LowCostMems(uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x9E3779B97F4A7C15ull);
  std::normal_distribution<double> n(0.0, 1.0);
  auto v = [&](double s) { return Vec3{s * n(rng), s * n(rng), s * n(rng)}; };
  ErrorModel m = Ideal();
  m.gyro.offset = v(0.8 * kDeg);
  m.gyro.scale = v(0.015);
  m.gyro.misalignment = v(0.5 * kDeg);
  m.gyro.noise_density = 0.01 * kDeg;
  m.gyro.bias_walk = 0.002 * kDeg;
  m.accel.offset = v(0.3);
  m.accel.scale = v(0.015);
  m.accel.misalignment = v(0.5 * kDeg);
  m.accel.noise_density = 300e-6 * kGravity;
  m.mag.noise_density = 0.6 / std::sqrt(50.0);  // 0.6 uT per sample at 100 Hz
  m.mag.scale = v(0.01);
  m.hard_iron = v(20.0);
  m.soft_iron_diag = Vec3{1, 1, 1} + v(0.03);
  m.soft_iron_off = v(0.02);
  return m;
}

ErrorGenerator::ErrorGenerator(const ErrorModel& model, uint64_t seed) : model_(model), rng_(seed) {}

Vec3 ErrorGenerator::Apply(const TriadErrors& e, Vec3 x, Vec3* walk, double dt, double rate_hz) {
  if (e.bias_walk > 0 && dt > 0) {
    const double s = e.bias_walk * std::sqrt(dt);
    *walk += Vec3{s * n01_(rng_), s * n01_(rng_), s * n01_(rng_)};
  }
  Vec3 y = e.Sensitivity() * x + e.offset + *walk;
  if (e.noise_density > 0) {
    const double s = e.noise_density * std::sqrt(0.5 * rate_hz);
    y += Vec3{s * n01_(rng_), s * n01_(rng_), s * n01_(rng_)};
  }
  return y;
}

RawSample ErrorGenerator::Read(int64_t t_us, Vec3 gyro, Vec3 f, Vec3 field, double rate_hz) {
  const double dt = last_t_us_ == INT64_MIN ? 0.0 : 1e-6 * static_cast<double>(t_us - last_t_us_);
  last_t_us_ = t_us;
  RawSample r;
  r.device_time_us = t_us;
  const Vec3 g = Apply(model_.gyro, gyro, &walk_gyro_, dt, rate_hz) + model_.gyro_g_sensitivity * f;
  const Vec3 a = Apply(model_.accel, f, &walk_accel_, dt, rate_hz);
  bool sat = false;
  for (int i = 0; i < 3; ++i) r.gyro[i] = ToCounts(g[i], model_.lsb.gyro, &sat);
  if (sat) r.flags |= kRawGyroSaturated;
  sat = false;
  for (int i = 0; i < 3; ++i) r.accel[i] = ToCounts(a[i], model_.lsb.accel, &sat);
  if (sat) r.flags |= kRawAccelSaturated;
  if (!model_.has_magnetometer) {
    r.flags |= kRawMagAbsent;
    return r;
  }
  // An upset field flips the permalloy film's magnetisation: the sensitivity inverts until set/reset.
  if (Norm(field) > model_.flip_threshold_uT) flipped_ = true;
  Vec3 b = model_.SoftIron() * field;
  if (flipped_) b = -1.0 * b;
  b += model_.hard_iron;
  const Vec3 m = Apply(model_.mag, b, &walk_mag_, dt, rate_hz);
  sat = false;
  for (int i = 0; i < 3; ++i) r.mag[i] = ToCounts(m[i], model_.lsb.mag, &sat);
  if (sat || Norm(field) > model_.mag.range) r.flags |= kRawMagSaturated;
  return r;
}

}  // namespace mocap::sensor
