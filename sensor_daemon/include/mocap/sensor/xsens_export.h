#pragma once
// Xsens MT Manager text exports (pure: the caller reads the file). One file per sensor; the files
// of a trial share a prefix, the trailing _<DeviceId> names the sensor. Handled: MT Manager 4.6 and
// 2019-2022 layouts; '//' header lines (Update Rate, DeviceId, Coordinate system); a header row
// whose delimiter is a tab, a comma, a semicolon or a single space (an empty cell is an empty
// field between two delimiters); columns in any order: PacketCounter, SampleTimeFine (10 kHz
// ticks), Acc_X..Z (m/s^2), Gyr_X..Z (rad/s), Mag_X..Z (normalised a.u.), and the on-board
// orientation as Quat_q0..q3, Mat[i][j] (sensor to earth, column-major i = row) or Roll/Pitch/Yaw
// (deg, ZYX). NaN cells: a row without a finite accelerometer or gyro is malformed (counted), a
// NaN magnetometer is none for that sample.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/common/quat.h"

namespace mocap::sensor {

struct XsensSample {
  int64_t t_us = 0;           // from SampleTimeFine (unwrapped), else PacketCounter / rate (unwrapped)
  int64_t packet = 0;         // PacketCounter, unwrapped (16 bits)
  Vec3 accel, gyro;           // m/s^2 specific force, rad/s; sensor frame
  Vec3 mag{NAN, NAN, NAN};    // a.u. (1 = the local field at calibration), NaN: none
  std::optional<Quat> q_es;   // the device's own orientation: sensor to its earth frame (frame)
};

struct XsensExport {
  std::string device_id;      // from the header (DeviceId) or the file name's _XXXXXXXX
  double rate_hz = 0;         // Update Rate header, else the default given
  std::string frame = "ENU";  // "Coordinate system" header (Xsens' default ENU)
  std::vector<XsensSample> samples;
  int64_t rows_malformed = 0; // rows without finite accelerometer and gyro, or unparsable
  int64_t packets_lost = 0;   // PacketCounter gaps
  bool has_mag = false, has_orientation = false;
};

/// Throws std::invalid_argument naming `name` and the line for a file that is not an export (no
/// header row with Acc and Gyr columns). Malformed rows are counted, not thrown.
XsensExport ParseXsensExport(std::string_view text, const std::string& name, double default_rate_hz = 100);

}  // namespace mocap::sensor
