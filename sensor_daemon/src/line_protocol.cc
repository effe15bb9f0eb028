#include "mocap/sensor/line_protocol.h"
#include "mocap/common/number.h"

#include <cstdint>

#include <charconv>
#include <cmath>
#include <cstdio>

#include "mocap/common/csv.h"

namespace mocap::sensor {

const char* LineErrorName(LineError e) {
  switch (e) {
    case LineError::kOk: return "ok";
    case LineError::kEmpty: return "empty line";
    case LineError::kNoStart: return "no $MARG start";
    case LineError::kNoChecksum: return "no checksum";
    case LineError::kBadChecksum: return "bad checksum";
    case LineError::kFieldCount: return "wrong field count";
    case LineError::kBadNumber: return "not a number";
    case LineError::kOutOfRange: return "count out of range";
    case LineError::kTooLong: return "line too long";
  }
  return "?";
}

unsigned Checksum(std::string_view body) {
  unsigned c = 0;
  for (char ch : body) c ^= static_cast<unsigned char>(ch);
  return c;
}

namespace {
int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}
}  // namespace

LineError ParseMargLine(std::string_view line, RawSample* out) {
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.remove_suffix(1);
  if (line.empty()) return LineError::kEmpty;
  if (line.size() > kMaxLineLength) return LineError::kTooLong;
  if (line.substr(0, 6) != "$MARG,") return LineError::kNoStart;
  const size_t star = line.rfind('*');
  if (star == std::string_view::npos || star + 3 != line.size()) return LineError::kNoChecksum;
  const int h = HexDigit(line[star + 1]), l = HexDigit(line[star + 2]);
  if (h < 0 || l < 0) return LineError::kNoChecksum;
  const std::string_view body = line.substr(1, star - 1);
  if (Checksum(body) != static_cast<unsigned>(h * 16 + l)) return LineError::kBadChecksum;
  const auto f = csv::Split(body.substr(5));  // after "MARG,"
  if (f.size() != 11) return LineError::kFieldCount;
  RawSample s;
  uint64_t t = 0;
  if (!ParseInteger(f[0], &t) || t > static_cast<uint64_t>(INT64_MAX)) return LineError::kBadNumber;
  s.device_time_us = static_cast<int64_t>(t);
  int32_t* dst[9] = {&s.gyro[0], &s.gyro[1], &s.gyro[2], &s.accel[0], &s.accel[1], &s.accel[2],
                     &s.mag[0], &s.mag[1], &s.mag[2]};
  const bool no_mag = f[7].empty() && f[8].empty() && f[9].empty();
  for (int i = 0; i < 9; ++i) {
    if (i >= 6 && no_mag) {
      *dst[i] = 0;
      continue;
    }
    long v = 0;
    if (!ParseInteger(f[1 + i], &v)) return LineError::kBadNumber;
    if (v < kCountMin || v > kCountMax) return LineError::kOutOfRange;
    *dst[i] = static_cast<int32_t>(v);
  }
  if (no_mag) s.flags |= kRawMagAbsent;
  if (f[10].empty()) {
    s.temperature = NAN;
  } else {
    double temp = 0;
    if (!ParseNumber(f[10], &temp)) return LineError::kBadNumber;
    // A board's temperature, deg C: beyond -273.15..1000 it is no reading (and 1e45 is no float).
    if (!(temp >= -273.15 && temp <= 1000)) return LineError::kOutOfRange;
    s.temperature = static_cast<float>(temp);
  }
  auto sat = [](const int32_t* c) {
    for (int i = 0; i < 3; ++i)
      if (c[i] <= kCountMin || c[i] >= kCountMax) return true;
    return false;
  };
  if (sat(s.gyro)) s.flags |= kRawGyroSaturated;
  if (sat(s.accel)) s.flags |= kRawAccelSaturated;
  if (!no_mag && sat(s.mag)) s.flags |= kRawMagSaturated;
  *out = s;
  return LineError::kOk;
}

std::string FormatCommand(std::string_view body) {
  char cs[8];
  std::snprintf(cs, sizeof cs, "*%02X\r\n", Checksum(body));
  return "$" + std::string(body) + cs;
}

std::string FormatMargLine(const RawSample& s) {
  char body[160];
  if (s.flags & kRawMagAbsent) {
    std::snprintf(body, sizeof body, "MARG,%lld,%d,%d,%d,%d,%d,%d,,,,%.2f", static_cast<long long>(s.device_time_us),
                  s.gyro[0], s.gyro[1], s.gyro[2], s.accel[0], s.accel[1], s.accel[2], s.temperature);
  } else {
    std::snprintf(body, sizeof body, "MARG,%lld,%d,%d,%d,%d,%d,%d,%d,%d,%d,%.2f",
                  static_cast<long long>(s.device_time_us), s.gyro[0], s.gyro[1], s.gyro[2], s.accel[0], s.accel[1],
                  s.accel[2], s.mag[0], s.mag[1], s.mag[2], s.temperature);
  }
  return FormatCommand(body);
}

bool ParseRawCsvLine(std::string_view line, RawSample* out, std::string* error) {
  double v[11];
  if (!csv::ParseNumbers(line, 11, v, error)) return false;
  RawSample s;
  // A device time that fits an int64 (us; found by fuzz_marg_line: 1.2e20 was cast, undefined).
  if (!(std::fabs(v[0]) <= 4e18)) {
    *error = "t_us is not a finite time that fits 64 bits";
    return false;
  }
  s.device_time_us = static_cast<int64_t>(v[0]);
  int32_t* dst[9] = {&s.gyro[0], &s.gyro[1], &s.gyro[2], &s.accel[0], &s.accel[1], &s.accel[2],
                     &s.mag[0], &s.mag[1], &s.mag[2]};
  const bool no_mag = std::isnan(v[7]) && std::isnan(v[8]) && std::isnan(v[9]);
  for (int i = 0; i < 9; ++i) {
    if (i >= 6 && no_mag) continue;
    if (!(v[1 + i] >= kCountMin && v[1 + i] <= kCountMax) || v[1 + i] != std::floor(v[1 + i])) {
      *error = "field " + std::to_string(i + 2) + " is not a 16-bit count";
      return false;
    }
    *dst[i] = static_cast<int32_t>(v[1 + i]);
  }
  if (no_mag) s.flags |= kRawMagAbsent;
  if (std::isfinite(v[10]) && !(v[10] >= -273.15 && v[10] <= 1000)) {
    *error = "field 11 is not a temperature (-273.15..1000 deg C)";
    return false;
  }
  s.temperature = static_cast<float>(v[10]);
  *out = s;
  return true;
}

std::string FormatRawCsvLine(const RawSample& s) {
  char b[200];
  if (s.flags & kRawMagAbsent)
    std::snprintf(b, sizeof b, "%lld,%d,%d,%d,%d,%d,%d,nan,nan,nan,%.2f", static_cast<long long>(s.device_time_us),
                  s.gyro[0], s.gyro[1], s.gyro[2], s.accel[0], s.accel[1], s.accel[2], s.temperature);
  else
    std::snprintf(b, sizeof b, "%lld,%d,%d,%d,%d,%d,%d,%d,%d,%d,%.2f", static_cast<long long>(s.device_time_us),
                  s.gyro[0], s.gyro[1], s.gyro[2], s.accel[0], s.accel[1], s.accel[2], s.mag[0], s.mag[1], s.mag[2],
                  s.temperature);
  return b;
}

}  // namespace mocap::sensor
