#include "mocap/sensor/simulator.h"

#include <algorithm>
#include <cmath>

namespace mocap::sensor {

Vec3 SiteField::FieldNed() const {
  const double d = dip_deg * M_PI / 180.0, c = declination_deg * M_PI / 180.0;
  return strength_uT * Vec3{std::cos(d) * std::cos(c), std::cos(d) * std::sin(c), std::sin(d)};
}

Vec3 SiteField::FieldNedAt(Vec3 p_W) const {
  const Vec3 b = FieldNed();
  if (twist_deg_per_m == 0.0) return b;
  const double a = twist_deg_per_m * M_PI / 180.0 * Dot(p_W, twist_axis_W);
  const double c = std::cos(a), s = std::sin(a);
  return {c * b.x - s * b.y, s * b.x + c * b.y, b.z};
}

Vec3 MagneticDipole::FieldAt(Vec3 moment, Vec3 r) {
  const double n = Norm(r), d = std::max(n, 0.01);
  const Vec3 u = n > 0 ? (1.0 / n) * r : Vec3{0, 0, 1};
  return (0.1 / (d * d * d)) * (3.0 * Dot(moment, u) * u - moment);
}

MargSimulator::MargSimulator(const Motion& motion, const SimulatorConfig& config)
    : motion_(motion), config_(config), gen_(config.errors, config.seed) {}

MargSimulator::Truth MargSimulator::MotionTruth(double t) const {
  Truth tr;
  tr.motion = motion_.At(t);
  const Quat& q = tr.motion.q_WS;
  const Vec3 p = tr.motion.p_W;
  Vec3 field_W = config_.site.FieldNedAt(p);
  Vec3 field_S_extra;
  for (const auto& d : config_.disturbances)
    if (t >= d.t0 && t < d.t1) {
      field_W += d.field_W;
      field_S_extra += d.field_S;
    }
  for (const auto& m : config_.dipoles) {
    if (!(t >= m.t0 && t < m.t1)) continue;
    if (m.attached)
      field_S_extra += MagneticDipole::FieldAt(m.moment, -1.0 * m.p_W);
    else
      field_W += MagneticDipole::FieldAt(m.moment, p - (m.p_W + (m.t0 > -1e299 ? t - m.t0 : t) * m.velocity_W));
  }
  tr.gyro = tr.motion.w_S;
  tr.specific_force = RotateInverse(q, tr.motion.a_W - Vec3{0, 0, kGravity});
  tr.field = RotateInverse(q, field_W) + field_S_extra;
  return tr;
}

MargSimulator::Truth MargSimulator::TruthAt(double t) const {
  Truth tr = MotionTruth(t);
  tr.specific_force += ExtraForce(t);
  return tr;
}

Vec3 MargSimulator::ExtraForce(double t) const {
  Vec3 f;
  for (const auto& v : config_.vibrations)
    if (t >= v.t0 && t < v.t1) f += std::sin(2 * M_PI * v.frequency_hz * (t - v.t0)) * v.amplitude_S;
  for (const auto& k : config_.taps)
    if (t >= k.t0 && t < k.t0 + k.duration_s)
      f += k.peak_m_s2 * std::sin(2 * M_PI * (t - k.t0) / k.duration_s) * k.direction_S;
  return f;
}

Vec3 MargSimulator::ExtraForceMean(double a, double b) const {
  if (!(b > a)) return ExtraForce(a);
  // Each term is a sine of its own phase w (s - s0) over its own window [s0, s1): its integral
  // over [a, b] is the cosine's difference over the overlap, divided by w.
  Vec3 integral;
  auto add = [&](double s0, double s1, double w, double amplitude, Vec3 dir) {
    const double lo = std::max(a, s0), hi = std::min(b, s1);
    if (hi <= lo) return;
    integral += (amplitude * (std::cos(w * (lo - s0)) - std::cos(w * (hi - s0))) / w) * dir;
  };
  for (const auto& v : config_.vibrations) add(v.t0, v.t1, 2 * M_PI * v.frequency_hz, 1.0, v.amplitude_S);
  for (const auto& k : config_.taps)
    add(k.t0, k.t0 + k.duration_s, 2 * M_PI / k.duration_s, k.peak_m_s2, k.direction_S);
  return (1.0 / (b - a)) * integral;
}

RawSample MargSimulator::Sample(double t, double rate_hz) {
  const Truth tr = MotionTruth(t);
  const double dt = 1.0 / rate_hz;
  Vec3 gyro = tr.gyro;
  if (config_.gyro_interval_mean && t > 0)
    gyro = (1.0 / dt) * ToRotationVector(Conj(motion_.At(std::max(0.0, t - dt)).q_WS) * tr.motion.q_WS);
  const Vec3 force = tr.specific_force + (config_.accel_interval_mean && t > 0 ? ExtraForceMean(t - dt, t) : ExtraForce(t));
  RawSample r = gen_.Read(std::llround(t * 1e6), gyro, force, tr.field, rate_hz);
  r.temperature = static_cast<float>(config_.temperature_c);
  return r;
}

}  // namespace mocap::sensor
