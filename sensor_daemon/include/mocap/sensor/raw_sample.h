#pragma once
// A raw MARG sample as a 16-bit A/D board reports it, and the nominal count-to-unit scale.
#include <cstdint>

namespace mocap::sensor {

inline constexpr int32_t kCountMin = -32768, kCountMax = 32767;

/// Status bits of a raw sample (same values as marg_sample_t.FLAG_*).
enum RawFlags : uint32_t {
  kRawGyroSaturated = 1,
  kRawAccelSaturated = 2,
  kRawMagSaturated = 4,
  kRawMagAbsent = 8,
};

struct RawSample {
  int64_t device_time_us = 0;  // the board's own clock
  int32_t gyro[3] = {0, 0, 0};   // counts
  int32_t accel[3] = {0, 0, 0};  // counts
  int32_t mag[3] = {0, 0, 0};    // counts (unused when kRawMagAbsent)
  float temperature = 25.0f;     // deg C
  uint32_t flags = 0;
};

/// Nominal sensitivity: SI units per count, as the chip's datasheet gives for its range setting.
/// Defaults: an MPU-9250-class board at +-2000 deg/s, +-16 g, AK8963 16-bit magnetometer.
struct CountScale {
  double gyro = 2000.0 / 32768.0 * 3.14159265358979323846 / 180.0;  // rad/s per count (16.4 LSB per deg/s)
  double accel = 16.0 * 9.80665 / 32768.0;                           // m/s^2 per count (2048 LSB/g)
  double mag = 0.15;                                                 // uT per count
};

}  // namespace mocap::sensor
