#pragma once
// The error model of one MARG board (pure, deterministic with a seed).
//
// For each triad (gyro, accelerometer, magnetometer) the reading in counts is
//   counts = clip(round((M * (S * x) + offset + bias_walk(t) + noise) / lsb))
// with x the true value in the sensor frame (rad/s, m/s^2, uT), S = diag(1 + scale) the scale
// factor error, M = I + [misalignment] (small-angle cross-axis coupling, off-diagonal only), offset
// the null offset, bias_walk a random walk, noise white. The magnetometer first gets hard iron h and
// soft iron W: x_mag = W * B + h. Saturation: counts outside the 16-bit range clip and flag.
// Magnetometer polarity flip: a field above flip_threshold_uT (the paper's HMC100x: ~30 gauss =
// 3000 uT) inverts the sensitivity until SetReset() (the set/reset pulse).
#include <cstdint>
#include <random>
#include <string>

#include "mocap/common/quat.h"
#include "mocap/sensor/raw_sample.h"

namespace mocap::sensor {

/// Parameters of one triad. Units: those of the quantity (rad/s, m/s^2 or uT) unless stated.
struct TriadErrors {
  Vec3 offset;              // null offset
  Vec3 scale;               // scale factor error, fraction (0.01 = +1%)
  Vec3 misalignment;        // cross-axis terms (m_xy, m_xz, m_yz), rad; M is symmetric
  double noise_density = 0; // white noise density, unit/sqrt(Hz): per-sample sigma = density*sqrt(rate/2)
  double bias_walk = 0;     // bias random walk, unit/sqrt(s): the bias changes by sigma*sqrt(dt)
  double range = 0;         // full scale, unit (counts saturate at +-32767)
  /// The sensitivity C = M S (reading = C x + offset + walk + noise).
  Mat3 Sensitivity() const;
};

struct ErrorModel {
  TriadErrors gyro, accel, mag;
  Vec3 hard_iron;           // uT, added to the field in the sensor frame
  Vec3 soft_iron_diag{1, 1, 1};
  Vec3 soft_iron_off;       // symmetric off-diagonal terms (xy, xz, yz)
  /// The gyro's sensitivity to the specific force (g-sensitivity), rad/s per m/s^2, row i the
  /// gyro axis i: the reading gains G f (f the true specific force, sensor frame). MEMS gyros
  /// specify ~0.1 deg/s/g (MPU-9250, MPU-6050 datasheets: "linear acceleration sensitivity"); a
  /// bias measured in one orientation is then wrong in another. Zero by default (LowCostMems too).
  Mat3 gyro_g_sensitivity{{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}};
  double flip_threshold_uT = 3000.0;
  bool has_magnetometer = true;
  CountScale lsb;
  /// The soft-iron matrix W (symmetric).
  Mat3 SoftIron() const;
  /// The exact calibration of this board (what a perfect calibration recovers), for the
  /// simulator's "sim-truth" calibration: corrected = matrix * (nominal - offset).
  struct Inverse {
    Mat3 gyro, accel, mag;
    Vec3 gyro_offset, accel_offset, mag_offset;
  };
  Inverse ExactInverse() const;

  /// Realistic low-cost MEMS board (MPU-9250 class) with errors drawn from `seed`: gyro null
  /// offset +-1.5 deg/s (1 sigma 0.8), scale +-1.5%, misalignment 0.5 deg, noise 0.01 deg/s/sqrt(Hz),
  /// bias walk 0.002 deg/s/sqrt(s); accelerometer offset 0.3 m/s^2 (30 mg), scale 1.5%, misalignment
  /// 0.5 deg, noise 300 ug/sqrt(Hz); magnetometer noise 0.6 uT per sample at 100 Hz, hard iron
  /// 20 uT, soft iron 3% and 2% off-diagonal, range 4900 uT.
  static ErrorModel LowCostMems(uint64_t seed);
  /// The same board with no errors at all (ranges and resolution kept).
  static ErrorModel Ideal();
};

/// Generates readings from true values, keeping the random state (bias walks, flip) between calls.
class ErrorGenerator {
 public:
  ErrorGenerator(const ErrorModel& model, uint64_t seed);

  /// True gyro (rad/s), specific force (m/s^2), field (uT) in the sensor frame at device time
  /// t_us, sampled at rate_hz (for the noise bandwidth). Returns the counts.
  RawSample Read(int64_t t_us, Vec3 gyro, Vec3 specific_force, Vec3 field, double rate_hz);

  /// The set/reset pulse: restores the magnetometer polarity.
  void SetReset() { flipped_ = false; }
  bool flipped() const { return flipped_; }
  const ErrorModel& model() const { return model_; }
  /// Current bias (offset + walk) of each triad, in its unit.
  Vec3 gyro_bias() const { return model_.gyro.offset + walk_gyro_; }

 private:
  Vec3 Apply(const TriadErrors& e, Vec3 x, Vec3* walk, double dt, double rate_hz);
  ErrorModel model_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> n01_{0.0, 1.0};
  Vec3 walk_gyro_, walk_accel_, walk_mag_;
  int64_t last_t_us_ = INT64_MIN;
  bool flipped_ = false;
};

/// Counts clipped to the 16-bit range; sets *saturated when clipped.
int32_t ToCounts(double value, double lsb, bool* saturated);

}  // namespace mocap::sensor
