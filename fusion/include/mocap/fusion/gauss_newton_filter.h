#pragma once
// The seed paper's quaternion complementary filter (Vanitha, Palanisamy, Mani; after Bachmann et al.),
// implemented from its equations as the baseline. Pure: no I/O, no clock.
//
//  Eq. 1       rate quaternion  qdot = 1/2 q (x) (0, w_B)
//  Eq. 3-10    measurement y0 = [h; b] (unit gravity direction and unit field, body frame), prediction
//              y(q) = [q^-1 m q; q^-1 n q] with m = (0,0,0,1) (NED down) and n the reference field
//  Eq. 11-12   full Gauss-Newton step  dq_full = (X^T X)^-1 X^T eps, X = dy/dq (4 unknowns)
//  Eq. 16-19   reduced form: dq = q (x) v, v a pure quaternion (3 unknowns)
//  Eq. 20      magnetometer rows weighted by rho (weight rho^2 in the normal equations)
//  Eq. 13-15   q_{n+1} = q_n + k dt dq_full + qdot dt, then normalised (Fig. 1)
//
// Notes on the equations (see shared/FILTER_NOTES.md): the accelerometer measures specific force, so
// h = -a/|a|; the full form uses q* (not q^-1) in y(q) so that X has full rank 4 (y scales with |q|^2).
// Eq. 15 is applied predict-then-correct: the rate term with the gyro sample of this step over dt,
// then the Gauss-Newton step about that prediction against this step's accelerometer and
// magnetometer, so the output is the estimate at the time of the sample. (Literally, both terms at
// q_n, the estimate leads by |w| dt: 0.45 deg at 90 deg/s and 200 Hz.)
#include "mocap/common/quat.h"
#include "mocap/fusion/earth_frame.h"

namespace mocap::fusion {

struct GaussNewtonParams {
  enum class Form { kFull, kReduced };
  /// Filter gain k of Eq. 14 (alpha = k dt), 1/s. Range (0, 1/dt]. Default 1.0 (the paper's setting).
  double gain = 1.0;
  /// Magnetometer weight rho of Eq. 20, dimensionless, > 0. Default 1.0 (equal weight).
  double rho = 1.0;
  /// Kf: full 4-unknown Gauss-Newton (Eq. 11) or the reduced 3-unknown form (Eq. 16-19). Default reduced.
  Form form = Form::kReduced;
  /// Gauss-Newton iterations per sample, >= 1. Default 1 (the paper's).
  int iterations = 1;
  /// Frame of Orientation(). Default NED (the paper's).
  EarthFrame frame = EarthFrame::kNed;
};

class GaussNewtonFilter {
 public:
  /// Throws std::invalid_argument naming the parameter if a value is out of range.
  explicit GaussNewtonFilter(const GaussNewtonParams& params = {});

  /// One sample. gyr rad/s, acc m/s^2 specific force, mag any unit (NaN = no magnetometer, 6D),
  /// all in the body frame; dt seconds since the previous sample (ignored on the first one).
  /// The first valid sample initialises q from acc/mag (TRIAD) and fixes the earth-field reference n.
  /// Samples with non-finite gyro/acc, or dt <= 0, are skipped and counted.
  void Update(Vec3 gyr, Vec3 acc, Vec3 mag, double dt);

  /// One Gauss-Newton correction step (Eq. 11 or 16-19) for the measured unit vectors, without
  /// applying it: the full form returns a 4-vector dq, the reduced form q (x) (0, v).
  Quat CorrectionStep(const Quat& q_NB, Vec3 h_B, Vec3 b_B, bool use_mag) const;

  /// q_FB, body-to-earth, in params().frame.
  Quat Orientation() const { return NedToFrame(q_NB_, params_.frame); }
  Quat OrientationNed() const { return q_NB_; }
  bool initialised() const { return initialised_; }
  /// Reference field direction n in NED (unit), fixed at initialisation unless set.
  Vec3 reference_field() const { return n_N_; }
  void SetReferenceField(Vec3 n_N) { n_N_ = Normalized(n_N); }
  void SetOrientation(const Quat& q_FB) { q_NB_ = Normalized(FrameToNed(q_FB, params_.frame)); initialised_ = true; }
  long skipped_samples() const { return skipped_; }
  const GaussNewtonParams& params() const { return params_; }

 private:
  GaussNewtonParams params_;
  Quat q_NB_;
  Vec3 n_N_{1, 0, 0};
  bool initialised_ = false;
  long skipped_ = 0;
};

/// Attitude from one accelerometer/magnetometer pair (TRIAD): z_N along -acc, x_N toward the
/// horizontal part of mag. With a NaN/degenerate mag the heading is chosen so that the body x axis
/// points north (yaw = 0). Returns q_NB.
Quat InitialOrientation(Vec3 acc, Vec3 mag);

}  // namespace mocap::fusion
