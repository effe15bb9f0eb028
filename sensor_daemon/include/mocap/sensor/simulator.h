#pragma once
// The MARG simulator (pure, deterministic with a seed): motion + site field + disturbances +
// the board's error model -> raw A/D samples.
#include <memory>
#include <vector>

#include "mocap/sensor/error_model.h"
#include "mocap/common/units.h"
#include "mocap/sensor/motion.h"

namespace mocap::sensor {

/// The local earth field of a site. NED: north is true north; declination turns the field east.
struct SiteField {
  double strength_uT = 50.0;     // total intensity, uT (Earth: 25-65)
  double dip_deg = 65.0;         // inclination below the horizon, deg (+ = down, northern hemisphere)
  double declination_deg = 3.0;  // east of true north, deg
  Vec3 FieldNed() const;
};

/// A magnetic disturbance active in [t0, t1): a field fixed in the world (steel, a magnet on the
/// table) and/or fixed in the sensor frame (a magnet or phone carried with the sensor), uT.
struct MagneticDisturbance {
  double t0 = 0, t1 = 0;
  Vec3 field_W;
  Vec3 field_S;
};

struct SimulatorConfig {
  SiteField site;
  ErrorModel errors = ErrorModel::LowCostMems(1);
  std::vector<MagneticDisturbance> disturbances;
  double temperature_c = 25.0;
  uint64_t seed = 1;
  /// The gyro reports the mean rate over the sample interval (exact rotation from the previous
  /// sample time to this one), as a MEMS gyro behind its digital low-pass does; false: the
  /// instantaneous rate. Default true.
  bool gyro_interval_mean = true;
};

class MargSimulator {
 public:
  /// `motion` must outlive the simulator.
  MargSimulator(const Motion& motion, const SimulatorConfig& config);

  /// The reading at time t (s since start), sampled at rate_hz. Call with increasing t.
  RawSample Sample(double t, double rate_hz);
  /// The true quantities at t, sensor frame: rate (rad/s), specific force (m/s^2), field (uT).
  struct Truth {
    MotionState motion;
    Vec3 gyro, specific_force, field;
  };
  Truth TruthAt(double t) const;
  /// Set/reset pulse to the magnetometer (clears a polarity flip).
  void SetReset() { gen_.SetReset(); }
  bool mag_flipped() const { return gen_.flipped(); }
  const SimulatorConfig& config() const { return config_; }

 private:
  const Motion& motion_;
  SimulatorConfig config_;
  ErrorGenerator gen_;
};


}  // namespace mocap::sensor
