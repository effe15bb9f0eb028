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

double MeanHeadingOffset(const std::vector<Quat>& est, const std::vector<Quat>& ref, const std::vector<bool>& use) {
  double sc = 0, ss = 0;
  for (size_t i = 0; i < est.size() && i < ref.size(); ++i) {
    if (i < use.size() && !use[i]) continue;
    if (!IsFinite(est[i]) || !IsFinite(ref[i])) continue;
    const Quat q = Normalized(est[i]) * Conj(Normalized(ref[i]));
    const double h = 2.0 * std::atan2(q.z, q.w);
    sc += std::cos(h);
    ss += std::sin(h);
  }
  return sc == 0 && ss == 0 ? 0.0 : std::atan2(ss, sc);
}

std::vector<OrientationError> HeadingAlignedErrors(const std::vector<Quat>& est, const std::vector<Quat>& ref,
                                                   const std::vector<bool>& use) {
  const Quat r = FromRotationVector({0, 0, -MeanHeadingOffset(est, ref, use)});
  std::vector<OrientationError> e(std::min(est.size(), ref.size()));
  for (size_t i = 0; i < e.size(); ++i) e[i] = ComputeOrientationError(r * est[i], ref[i]);
  return e;
}

}  // namespace mocap::fusion
