#include "mocap/sensor/error_model.h"

#include <algorithm>
#include <cmath>

namespace mocap::sensor {
namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr double kG = 9.80665;

Vec3 Symmetric(const Vec3& diag, const Vec3& off, Vec3 x) {
  return {diag.x * x.x + off.x * x.y + off.y * x.z, off.x * x.x + diag.y * x.y + off.z * x.z,
          off.y * x.x + off.z * x.y + diag.z * x.z};
}
}  // namespace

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
  m.accel.range = 16 * kG;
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
  m.accel.noise_density = 300e-6 * kG;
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
  const Vec3 sx{(1 + e.scale.x) * x.x, (1 + e.scale.y) * x.y, (1 + e.scale.z) * x.z};
  Vec3 y = Symmetric({1, 1, 1}, e.misalignment, sx) + e.offset + *walk;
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
  const Vec3 g = Apply(model_.gyro, gyro, &walk_gyro_, dt, rate_hz);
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
  Vec3 b = Symmetric(model_.soft_iron_diag, model_.soft_iron_off, field);
  if (flipped_) b = -1.0 * b;
  b += model_.hard_iron;
  const Vec3 m = Apply(model_.mag, b, &walk_mag_, dt, rate_hz);
  sat = false;
  for (int i = 0; i < 3; ++i) r.mag[i] = ToCounts(m[i], model_.lsb.mag, &sat);
  if (sat || Norm(field) > model_.mag.range) r.flags |= kRawMagSaturated;
  return r;
}

}  // namespace mocap::sensor
