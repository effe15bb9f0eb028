// NMEA 0183 (positioning::NmeaParser, as mocap-positiond reads a receiver or a file): line by line.
// A fix it reports must have finite coordinates within range.
#include <cmath>

#include "fuzz_support.h"
#include "mocap/positioning/nmea.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocap::positioning::NmeaParser parser;
  for (std::string_view line : mocap::fuzz::Lines(data, size)) {
    std::string_view body;
    mocap::positioning::CheckSentence(line, &body);
    mocap::positioning::GnssFix fix;
    bool have = false;
    parser.Feed(line, &fix, &have);
    if (have && fix.type != mocap::positioning::FixType::kNone &&
        !(std::fabs(fix.latitude_deg) <= 90 && std::fabs(fix.longitude_deg) <= 180 && std::isfinite(fix.height_m)))
      mocap::fuzz::Finding("fix outside the globe");
  }
  return 0;
}
