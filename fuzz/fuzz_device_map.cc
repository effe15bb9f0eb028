// Device-to-segment mappings (ops::ParseDeviceMap: mocap's "DEVICE = SEGMENT" lines or an
// OpenSense XsensDataReaderSettings XML) and the body-part names it resolves: anything that is
// not a mapping is std::invalid_argument; what comes out has a non-empty upper-case key and a
// real segment; the parse is linear (no regex engine on the input).
#include <cctype>
#include <stdexcept>
#include <string>

#include "fuzz_support.h"
#include "mocap/ops/recording_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  (void)mocap::ops::SegmentFromBodyName(text);
  std::map<std::string, mocap::Segment> m;
  try {
    m = mocap::ops::ParseDeviceMap(text, "fuzz.map");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  for (const auto& [k, s] : m) {
    if (k.empty()) mocap::fuzz::Finding("an empty device key");
    for (char c : k)
      if (std::islower(static_cast<unsigned char>(c))) mocap::fuzz::Finding("a device key not in upper case");
    if (static_cast<int>(s) < 0 || static_cast<int>(s) >= mocap::kNumSegments) mocap::fuzz::Finding("no such segment");
  }
  return 0;
}
