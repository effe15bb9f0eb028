// Xsens MT Manager text exports (sensor::ParseXsensExport): a file that is not an export is
// std::invalid_argument; every sample that comes out has a finite accelerometer and gyro, times
// that never go back, and a unit orientation when it has one.
#include <cmath>
#include <stdexcept>
#include <string>

#include "fuzz_support.h"
#include "mocap/sensor/xsens_export.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  mocap::sensor::XsensExport x;
  try {
    x = mocap::sensor::ParseXsensExport(text, "fuzz_00B42D4B.txt");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  int64_t last_packet = -1;
  for (const auto& s : x.samples) {
    if (!mocap::IsFinite(s.accel) || !mocap::IsFinite(s.gyro)) mocap::fuzz::Finding("a non-finite sample came out");
    if (s.packet <= last_packet) mocap::fuzz::Finding("packet counters went back");
    last_packet = s.packet;
    if (s.q_es && !(std::fabs(mocap::Norm(*s.q_es) - 1) < 1e-6)) mocap::fuzz::Finding("orientation not a unit quaternion");
  }
  if (!(x.rate_hz > 0)) mocap::fuzz::Finding("no rate");
  return 0;
}
