#pragma once
// x-io x-IMU3 recordings as the x-IMU3 GUI writes them (pure: the caller reads the files): one
// folder per device with Inertial.csv ("Timestamp (us)", gyroscope deg/s, accelerometer g),
// Magnetometer.csv (a.u., its own, lower rate and timestamps) and Quaternion.csv (the device's
// on-board AHRS, same timestamps as Inertial.csv; earth frame NWU). Device timestamps in us.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/common/quat.h"

namespace mocap::sensor {

struct XioSample {
  int64_t t_us = 0;          // device time
  Vec3 gyro, accel;          // rad/s, m/s^2 (specific force), sensor frame
  Vec3 mag{NAN, NAN, NAN};   // a.u. (the field ~1), resampled to t_us; NaN: none
  std::optional<Quat> q_ahrs;  // the on-board AHRS at t_us: sensor to NWU earth
};

struct XioRecording {
  std::vector<XioSample> samples;
  int64_t rows_malformed = 0;      // unparsable rows, non-finite values, times that go back
  int64_t inertial_gaps = 0;       // intervals longer than 1.5 median periods
  int64_t mag_samples = 0;
  double inertial_rate_hz = 0, mag_rate_hz = 0;  // from the median intervals
};

/// Parses the three files' texts (`quaternion` may be empty). `name`: for messages. The
/// magnetometer is interpolated to the inertial times (MagResampler, no carry: a recording has
/// every sample). Throws std::invalid_argument naming the file and line when a header is not
/// the x-IMU3 GUI's.
XioRecording ParseXioRecording(std::string_view inertial, std::string_view magnetometer, std::string_view quaternion,
                               const std::string& name);

}  // namespace mocap::sensor
