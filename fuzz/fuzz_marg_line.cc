// The serial line protocol ($MARG lines, sensor::ParseMargLine) and the raw CSV recording lines
// (sensor::ParseRawCsvLine). A line that parses must format and parse back to the same sample.
#include <cstring>
#include <string>

#include "fuzz_support.h"
#include "mocap/sensor/line_protocol.h"

namespace {
bool Same(const mocap::sensor::RawSample& a, const mocap::sensor::RawSample& b) {
  return a.device_time_us == b.device_time_us && std::memcmp(a.gyro, b.gyro, sizeof a.gyro) == 0 &&
         std::memcmp(a.accel, b.accel, sizeof a.accel) == 0 && std::memcmp(a.mag, b.mag, sizeof a.mag) == 0 &&
         a.flags == b.flags;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (std::string_view line : mocap::fuzz::Lines(data, size)) {
    mocap::sensor::RawSample s;
    if (mocap::sensor::ParseMargLine(line, &s) == mocap::sensor::LineError::kOk) {
      mocap::sensor::RawSample back;
      if (mocap::sensor::ParseMargLine(mocap::sensor::FormatMargLine(s), &back) != mocap::sensor::LineError::kOk ||
          !Same(s, back))
        mocap::fuzz::Finding("$MARG line does not round-trip");
    }
    std::string error;
    mocap::sensor::RawSample c;
    mocap::sensor::ParseRawCsvLine(line, &c, &error);
  }
  return 0;
}
