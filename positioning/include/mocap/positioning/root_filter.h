#pragma once
// Smooth root position between low-rate fixes (pure: times are passed in).
//
// A constant-velocity Kalman filter per axis of the site frame (N, E, D): state (p, v), process
// noise a white acceleration of spectral density `accel_psd` (m^2/s^3), measurement a fix position
// with its 1-sigma per axis. A fix is applied at its time of validity (latency compensated: the
// innovation is against the state moved back by v * age). A fix whose normalised innovation exceeds
// the gate (chi^2, 3 degrees of freedom) is rejected and counted. Without accepted fixes the root is
// extrapolated for `max_extrapolation` s, then held, and reported lost after `lost_after` s; the
// next fix after a loss restarts the filter there.
#include <cmath>
#include <cstdint>

#include "mocap/common/quat.h"

namespace mocap::positioning {

struct RootFilterParams {
  double accel_psd = 0.5;          // m^2/s^3: white acceleration of a walking person (speed changes ~0.5-1 m/s^2)
  double gate_chi2 = 16.3;         // 3 dof, p = 0.001
  double fix_timeout = 1.5;        // s without an accepted fix before the state says extrapolated
  double max_extrapolation = 2.0;  // s of extrapolation after the last accepted fix
  double lost_after = 10.0;        // s without accepted fixes before the root is lost
  double initial_velocity_sigma = 2.0;  // m/s
};

/// Root states (body_posture_t.ROOT_* values).
enum class RootState : int8_t { kNone = 0, kFix = 1, kExtrapolated = 2, kLost = 3 };

class RootFilter {
 public:
  explicit RootFilter(const RootFilterParams& p = {});
  /// A fix of the root (antenna minus lever arm), W NED m, sigma per axis m, valid at t_fix_us.
  /// With the receiver's (Doppler) velocity v_W (m/s, NaN per axis = none) and its 1-sigma
  /// sigma_v (m/s), the velocity is a measurement too: a receiver's velocity is far better than
  /// the difference of its positions, so the smoothed root follows the wearer with less lag and
  /// noise. Returns false when gated out (the position decides).
  bool AddFix(Vec3 p_W, Vec3 sigma, int64_t t_fix_us, int64_t now_us, Vec3 v_W = {NAN, NAN, NAN},
              Vec3 sigma_v = {NAN, NAN, NAN});
  struct Out {
    Vec3 p_W, v_W, sigma;
    RootState state = RootState::kNone;
  };
  /// The estimate at now_us (predicted from the last update; does not change the filter).
  Out At(int64_t now_us) const;
  int64_t accepted() const { return accepted_; }
  int64_t rejected() const { return rejected_; }

 private:
  struct Axis {
    double p = 0, v = 0, Ppp = 0, Ppv = 0, Pvv = 0;
  };
  void Predict(Axis& a, double dt) const;
  RootFilterParams params_;
  Axis ax_[3];
  int64_t t_ = -1;           // time of the state, us
  int64_t last_accept_ = -1;
  int64_t accepted_ = 0, rejected_ = 0;
};

/// Root from an antenna fix: the antenna sits on segment s at `lever_S` (segment frame, from its
/// inboard end); `inboard_rel_W` is that inboard end relative to the root (the posture's forward
/// kinematics with the root at the origin), `q_WS` the segment's orientation.
inline Vec3 RootFromAntenna(Vec3 antenna_W, Vec3 inboard_rel_W, const Quat& q_WS, Vec3 lever_S) {
  return antenna_W - inboard_rel_W - Rotate(q_WS, lever_S);
}

}  // namespace mocap::positioning
