#pragma once
// The serial line protocol of a MARG board (pure parse/format), as a microcontroller reading a
// common 9-axis chip (MPU-9250/ICM-20948 class) prints it, one sample per line, NMEA-style:
//
//   $MARG,<t_us>,<gx>,<gy>,<gz>,<ax>,<ay>,<az>,<mx>,<my>,<mz>,<temp_c>*<HH>\r\n
//
// t_us: the board's clock, microseconds (unsigned, wraps are the host's concern); gx..mz: raw
// signed 16-bit counts; mx, my, mz empty when the board has no magnetometer; temp_c decimal degrees
// Celsius, may be empty; HH: two hex digits, the XOR of every byte between '$' and '*'.
// Lines are at most 120 bytes. Host-to-board commands use the same framing: "$SR" (magnetometer
// set/reset pulse), "$RATE,<hz>" (output rate).
#include <string>
#include <string_view>

#include "mocap/sensor/raw_sample.h"

namespace mocap::sensor {

enum class LineError {
  kOk = 0,
  kEmpty,          // blank line
  kNoStart,        // does not start with "$MARG,"
  kNoChecksum,     // no "*HH" at the end
  kBadChecksum,    // checksum mismatch
  kFieldCount,     // not 11 fields
  kBadNumber,      // a field is not a number of the right kind
  kOutOfRange,     // a count outside the 16-bit range
  kTooLong,        // longer than kMaxLineLength
};
inline constexpr size_t kMaxLineLength = 120;
const char* LineErrorName(LineError e);

/// Parses one line (without or with its "\r\n"). On kOk fills *out.
LineError ParseMargLine(std::string_view line, RawSample* out);
/// The line of a sample, "\r\n" included.
std::string FormatMargLine(const RawSample& s);
/// A framed command ("SR" -> "$SR*HH\r\n").
std::string FormatCommand(std::string_view body);
/// XOR checksum of a byte range.
unsigned Checksum(std::string_view body);

/// One line of a raw CSV recording: t_us,gx,gy,gz,ax,ay,az,mx,my,mz,temp (counts; nan in mx..mz =
/// no magnetometer). Header: kRawCsvHeader.
inline constexpr const char* kRawCsvHeader = "t_us,gx,gy,gz,ax,ay,az,mx,my,mz,temp";
bool ParseRawCsvLine(std::string_view line, RawSample* out, std::string* error);
std::string FormatRawCsvLine(const RawSample& s);

}  // namespace mocap::sensor
