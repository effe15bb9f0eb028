#include "mocap/positioning/root_acceleration.h"

#include <algorithm>
#include <cmath>

namespace mocap::positioning {

void RootAcceleration::AddVelocity(Vec3 v, int64_t t) {
  if (!std::isfinite(v.x) || !std::isfinite(v.y)) return;
  if (!std::isfinite(v.z)) v.z = 0;
  if (t_last_ >= 0 && t <= t_last_) return;
  ++n_;
  const double dt = t_last_ < 0 ? 0 : 1e-6 * static_cast<double>(t - t_last_);
  if (t_last_ < 0 || dt > p_.max_gap) {
    // The first velocity, or back after a gap: a new start, no acceleration known yet.
    v_last_ = v;
    t_last_ = t;
    a_ = {0, 0, 0};
    have_a_ = false;
    return;
  }
  auto clamp = [&](double x) { return std::clamp(x, -p_.max_accel, p_.max_accel); };
  const Vec3 q{clamp((v.x - v_last_.x) / dt), clamp((v.y - v_last_.y) / dt), clamp((v.z - v_last_.z) / dt)};
  const double k = have_a_ ? 1.0 - std::exp(-dt / p_.tau) : 1.0;
  a_ = a_ + k * (q - a_);
  have_a_ = true;
  v_last_ = v;
  t_last_ = t;
}

Vec3 RootAcceleration::At(int64_t now) const {
  if (!have_a_ || 1e-6 * static_cast<double>(now - t_last_) > p_.max_gap) return {0, 0, 0};
  return a_;
}

}  // namespace mocap::positioning
