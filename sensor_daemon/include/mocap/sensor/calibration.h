#pragma once
// A sensor's calibration: counts -> SI (pure). The file format is plain text, one "key = value"
// per line, '#' starts a comment (see sensor_daemon/README.md):
//
//   format = mocap-calibration-1
//   sensor_id = imu-0007
//   gyro.lsb = 0.00106526          # rad/s per count (nominal)
//   gyro.offset = 0.01 -0.02 0.003 # rad/s, subtracted after the nominal scale
//   gyro.matrix = 1 0 0  0 1 0  0 0 1
//   accel.lsb / accel.offset / accel.matrix     (m/s^2)
//   mag.lsb / mag.offset / mag.matrix           (uT; offset = hard iron, matrix = soft iron^-1)
//   mag.present = true
//   field.strength_uT = 49.8       # local earth field reference of the session (optional)
//   field.dip_deg = 64.9
//   quality.* = ...                # residuals and verdicts written by mocap-calibrate
//
// calibrated = matrix * (counts * lsb - offset), per triad.
#include <map>
#include <string>
#include <string_view>

#include "mocap/common/quat.h"
#include "mocap/sensor/raw_sample.h"

namespace mocap::sensor {

struct TriadCalibration {
  double lsb = 1;  // SI unit per count
  Vec3 offset;
  Mat3 matrix;     // identity by default
  Vec3 Apply(const int32_t counts[3]) const;
  Vec3 Apply(Vec3 nominal) const;  // nominal = counts * lsb
};

struct Calibration {
  std::string sensor_id;
  /// "six-position" (the guided calibration of a board's counts, mocap-calibrate) or "factory" (a
  /// device that delivers calibrated SI units itself, e.g. Xsens, x-IMU3: the triads' lsb are
  /// unused, their offset and matrix are corrections on top, identity by default; the
  /// magnetometer's hard/soft-iron fit stays available).
  std::string source = "six-position";
  TriadCalibration gyro, accel, mag;
  bool mag_present = true;
  double field_strength_uT = NAN;  // session reference, NaN if not measured
  double field_dip_deg = NAN;
  std::map<std::string, std::string> quality;  // "quality.<key>" lines, kept verbatim

  /// Identity calibration with the nominal count scale.
  static Calibration Nominal(const CountScale& lsb, const std::string& sensor_id = "");
  /// Identity corrections for a factory-calibrated device (source = factory).
  static Calibration Factory(const std::string& sensor_id = "");
};

/// Text of the file.
std::string FormatCalibration(const Calibration& c);
/// Parses the file's text; throws std::invalid_argument naming the line and key on any error
/// (unknown key, malformed number, missing required key, singular matrix).
Calibration ParseCalibration(std::string_view text, const std::string& source_name = "calibration");

}  // namespace mocap::sensor
