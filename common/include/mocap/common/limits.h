#pragma once
// Physical plausibility of a MARG sample (pure constants). No MEMS sensor worn on a body measures
// beyond these; a sample that does is damaged (a corrupt line, a bad calibration) and is rejected
// and counted, never integrated: one gyro value of 1e200 would otherwise make the filter NaN, one
// accelerometer value of 1e6 m/s^2 tip it over for seconds.
#include "mocap/common/quat.h"

namespace mocap::limits {

/// True when every component of v is within +-limit (a NaN component is not).
inline bool Within(const Vec3& v, double limit) {
  return std::fabs(v.x) <= limit && std::fabs(v.y) <= limit && std::fabs(v.z) <= limit;
}

inline constexpr double kMaxGyroRadS = 70.0;  // 4000 deg/s (the widest gyro ranges are 2000-4000 deg/s)
inline constexpr double kMaxAccelMs2 = 400.0;  // ~40 g (the widest worn accelerometers: 16-32 g)
inline constexpr double kMaxMagUt = 5000.0;    // 50 gauss (magnetometer ranges: 1300-4900 uT)

/// A position in a site's local frame (m from its origin) beyond this is not on the site: the
/// widest outdoor site is kilometres across; 1000 km still keeps double's precision (1e-10 m).
inline constexpr double kMaxLocalCoordinateM = 1e6;

}  // namespace mocap::limits
