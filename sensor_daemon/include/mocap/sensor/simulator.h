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
  /// A field whose direction changes across the site (a building's steel, a lab's floor): the
  /// field at p_W is turned about the down axis by twist_deg_per_m * (p_W . twist_axis_W), its
  /// strength and dip unchanged (the disturbance that no magnitude or dip test can see).
  double twist_deg_per_m = 0.0;
  Vec3 twist_axis_W{1, 0, 0};    // horizontal unit vector
  /// The field at the site's origin.
  Vec3 FieldNed() const;
  /// The field at p_W (the twist applied).
  Vec3 FieldNedAt(Vec3 p_W) const;
};

/// A point magnetic dipole fixed in the world, or attached to the sensor: a magnet, or a piece of
/// steel magnetised by the earth's field (moment along the field). Its field at r from it is
///   B = mu0/(4 pi) (3 r^ (m . r^) - m) / |r|^3,  mu0/(4 pi) = 0.1 uT m^3 / (A m^2)
/// (|r| clipped to 1 cm). A small neodymium magnet has m ~ 0.1-1 A m^2 (1 A m^2: 1600 uT at
/// 5 cm, 200 uT at 10 cm); a steel chair or cabinet ~1-10 A m^2 induced.
struct MagneticDipole {
  Vec3 p_W;                 // position at t0, m (world) - or the offset from the sensor, m (sensor frame)
  Vec3 moment;              // A m^2, world frame (or sensor frame when attached)
  Vec3 velocity_W;          // m/s: a magnet carried past (world-fixed dipoles only)
  bool attached = false;    // fixed to the sensor (p_W and moment in the sensor frame)
  double t0 = -1e300, t1 = 1e300;  // present in [t0, t1)
  /// The field at r (m) from the dipole, same frame as moment, uT.
  static Vec3 FieldAt(Vec3 moment, Vec3 r);
};

/// A vibration of the sensor's mount in [t0, t1): a sinusoidal acceleration in the sensor frame
/// (a vehicle, a machine, a treadmill), m/s^2 amplitude. Translational: the orientation is
/// unchanged (its displacement is a/(2 pi f)^2: 0.1 mm at 50 Hz, 1 g).
struct Vibration {
  double t0 = 0, t1 = 0;
  double frequency_hz = 50;
  Vec3 amplitude_S;
};

/// A tap or knock at t0: one full period of a sine of acceleration (no net velocity: the sensor
/// ends where it was) of length duration_s along direction_S (unit) with peak_m_s2.
struct Tap {
  double t0 = 0;
  double duration_s = 0.01;
  Vec3 direction_S{0, 0, 1};
  double peak_m_s2 = 50;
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
  std::vector<MagneticDipole> dipoles;
  std::vector<Vibration> vibrations;
  std::vector<Tap> taps;
  double temperature_c = 25.0;
  uint64_t seed = 1;
  /// The gyro reports the mean rate over the sample interval (exact rotation from the previous
  /// sample time to this one), as a MEMS gyro behind its digital low-pass does; false: the
  /// instantaneous rate. Default true.
  bool gyro_interval_mean = true;
  /// The accelerometer reports the vibrations' and taps' force as its exact mean over the sample
  /// interval (a knock shorter than the interval is seen smeared over the sample, as an
  /// accelerometer behind its digital low-pass sees it, not as the instant the sample was taken
  /// at, which turns a 5 ms knock at 200 Hz into a random 0-100 % of its peak); false: the
  /// instantaneous force. Default true.
  bool accel_interval_mean = true;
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
  /// The vibrations' and taps' specific force at t, sensor frame, m/s^2.
  Vec3 ExtraForce(double t) const;
  /// Its exact mean over [a, b] (a == b: ExtraForce(a)).
  Vec3 ExtraForceMean(double a, double b) const;
  /// Set/reset pulse to the magnetometer (clears a polarity flip).
  void SetReset() { gen_.SetReset(); }
  bool mag_flipped() const { return gen_.flipped(); }
  const SimulatorConfig& config() const { return config_; }

 private:
  /// TruthAt without the vibrations' and taps' force.
  Truth MotionTruth(double t) const;
  const Motion& motion_;
  SimulatorConfig config_;
  ErrorGenerator gen_;
};


}  // namespace mocap::sensor
