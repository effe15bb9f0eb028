#include "mocap/fusion/orientation_error.h"

#include <algorithm>
#include <cmath>

namespace mocap::fusion {

OrientationError ComputeOrientationError(const Quat& q_est, const Quat& q_ref) {
  OrientationError e;
  if (!IsFinite(q_est) || !IsFinite(q_ref)) {
    e.total = e.heading = e.inclination = NAN;
    return e;
  }
  const Quat q = Normalized(Normalized(q_est) * Conj(Normalized(q_ref)));
  const double w = std::fabs(q.w);
  e.total = 2.0 * std::acos(std::min(1.0, w));
  e.heading = 2.0 * std::atan(std::fabs(q.z / q.w));
  e.inclination = 2.0 * std::acos(std::min(1.0, std::sqrt(q.w * q.w + q.z * q.z)));
  return e;
}

ErrorRmse Rmse(const std::vector<OrientationError>& errors, const std::vector<bool>& use) {
  ErrorRmse r;
  double st = 0, sh = 0, si = 0;
  for (size_t i = 0; i < errors.size(); ++i) {
    if (i < use.size() && !use[i]) continue;
    const auto& e = errors[i];
    if (!std::isfinite(e.total)) continue;
    st += e.total * e.total;
    sh += e.heading * e.heading;
    si += e.inclination * e.inclination;
    ++r.samples;
  }
  if (r.samples == 0) return {NAN, NAN, NAN, 0};
  r.total = std::sqrt(st / r.samples);
  r.heading = std::sqrt(sh / r.samples);
  r.inclination = std::sqrt(si / r.samples);
  return r;
}

}  // namespace mocap::fusion
