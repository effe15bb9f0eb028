#pragma once
// Detects the magnetometer polarity flip (pure). The dip of the field against gravity does not
// depend on orientation: sin(dip) = -(a.m)/(|a||m|) with a the specific force. A flipped sensor
// reads -B, which inverts the dip. The detector low-passes sin(dip) over quasi-static samples only
// (|a| within 10% of gravity: linear acceleration tilts the measured vertical), and reports a flip
// once the filtered value has stayed beyond -sin(dip_ref)/2 for `persist` seconds of such samples
// (hysteresis: it clears only above +sin(dip_ref)/2). Needs |dip_ref| > ~12 deg to tell.
#include "mocap/common/quat.h"

namespace mocap::sensor {

class MagFlipDetector {
 public:
  /// dip_ref_deg: the site's dip (from the calibration file); NaN = learn it from the first
  /// `learn_time` s. tau: low-pass time constant, s.
  explicit MagFlipDetector(double dip_ref_deg = NAN, double tau = 0.5, double learn_time = 2.0,
                           double persist = 1.0);
  /// Calibrated specific force and field (any units), dt s. Returns flipped().
  bool Update(Vec3 accel, Vec3 mag, double dt);
  bool flipped() const { return flipped_; }
  /// After a set/reset pulse: start again from the reference.
  void Reset();
  double sin_dip() const { return lp_; }

 private:
  double ref_ = 0;      // sin(dip_ref)
  bool have_ref_ = false;
  double tau_, learn_time_, learned_t_ = 0, learn_sum_ = 0, persist_, evidence_t_ = 0;
  double g_ = 0;  // running estimate of |a| at rest
  double lp_ = 0;
  bool started_ = false, flipped_ = false;
};

}  // namespace mocap::sensor
