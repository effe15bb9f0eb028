// Calibration files (sensor::ParseCalibration): errors are std::invalid_argument; a calibration
// that parses must format and parse back.
#include <stdexcept>
#include <string>

#include "fuzz_support.h"
#include "mocap/sensor/calibration.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  mocap::sensor::Calibration c;
  try {
    c = mocap::sensor::ParseCalibration(text, "fuzz.cal");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  try {
    mocap::sensor::ParseCalibration(mocap::sensor::FormatCalibration(c), "again.cal");
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s\n", e.what());
    mocap::fuzz::Finding("a parsed calibration does not parse back");
  }
  return 0;
}
