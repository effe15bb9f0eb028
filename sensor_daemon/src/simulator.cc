#include "mocap/sensor/simulator.h"

#include <cmath>

namespace mocap::sensor {

Vec3 SiteField::FieldNed() const {
  const double d = dip_deg * M_PI / 180.0, c = declination_deg * M_PI / 180.0;
  return strength_uT * Vec3{std::cos(d) * std::cos(c), std::cos(d) * std::sin(c), std::sin(d)};
}

MargSimulator::MargSimulator(const Motion& motion, const SimulatorConfig& config)
    : motion_(motion), config_(config), gen_(config.errors, config.seed) {}

MargSimulator::Truth MargSimulator::TruthAt(double t) const {
  Truth tr;
  tr.motion = motion_.At(t);
  const Quat& q = tr.motion.q_WS;
  Vec3 field_W = config_.site.FieldNed();
  Vec3 field_S_extra;
  for (const auto& d : config_.disturbances)
    if (t >= d.t0 && t < d.t1) {
      field_W += d.field_W;
      field_S_extra += d.field_S;
    }
  tr.gyro = tr.motion.w_S;
  tr.specific_force = RotateInverse(q, tr.motion.a_W - Vec3{0, 0, kGravity});
  tr.field = RotateInverse(q, field_W) + field_S_extra;
  return tr;
}

RawSample MargSimulator::Sample(double t, double rate_hz) {
  const Truth tr = TruthAt(t);
  Vec3 gyro = tr.gyro;
  if (config_.gyro_interval_mean && t > 0) {
    const double dt = 1.0 / rate_hz;
    gyro = (1.0 / dt) * ToRotationVector(Conj(motion_.At(std::max(0.0, t - dt)).q_WS) * tr.motion.q_WS);
  }
  RawSample r = gen_.Read(std::llround(t * 1e6), gyro, tr.specific_force, tr.field, rate_hz);
  r.temperature = static_cast<float>(config_.temperature_c);
  return r;
}

}  // namespace mocap::sensor
