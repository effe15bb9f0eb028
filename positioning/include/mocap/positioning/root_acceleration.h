#pragma once
// The wearer's low-frequency linear acceleration from its velocity (pure: times are passed in).
// For velocity aiding of the attitude filters: a sustained acceleration (speeding up, a run
// around a curve: v^2 / r, 1.1 m/s^2 at 3.6 m/s on an 11.5 m radius) is indistinguishable from a
// tilt to an accelerometer, and the filters' low-pass does not average it out.
// Input: velocity fixes (a GNSS receiver's Doppler velocity, or a smoothed position's), NED m/s,
// at their time of validity. Output: the difference quotient of successive velocities, low-passed
// with time constant `tau`, clamped to `max_accel`; zero once no velocity came for `max_gap`.
// A missing vertical component (NaN) gives a zero vertical acceleration.
#include <cstdint>

#include "mocap/common/quat.h"

namespace mocap::positioning {

struct RootAccelerationParams {
  /// s: low-pass time constant. Short: the attitude filters low-pass their specific force (2 s
  /// and more) and the aiding must not lag the body's acceleration (mocap-posture-bench, 6 CMU
  /// clips: 1.0 s gave 2.43 deg on the run 09_01, 0.1 s 1.38 deg, 0.05 s 1.30 deg). Default 0.1.
  double tau = 0.1;
  double max_gap = 1.5;    // s without a velocity before the acceleration is zero
  double max_accel = 6.0;  // m/s^2 per axis: a larger quotient is an outlier, clamped
};

class RootAcceleration {
 public:
  explicit RootAcceleration(const RootAccelerationParams& p = {}) : p_(p) {}
  /// A velocity valid at t_us. Older than the last one: ignored.
  void AddVelocity(Vec3 v_W, int64_t t_us);
  /// The acceleration at now_us (zero when the last velocity is older than max_gap).
  Vec3 At(int64_t now_us) const;
  int64_t velocities() const { return n_; }

 private:
  RootAccelerationParams p_;
  Vec3 v_last_{0, 0, 0}, a_{0, 0, 0};
  int64_t t_last_ = -1;
  int64_t n_ = 0;
  bool have_a_ = false;
};

}  // namespace mocap::positioning
