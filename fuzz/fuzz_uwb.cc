// UWB tag position lines (positioning::ParseUwbLine, a DWM1001-style tag's shell output).
#include "fuzz_support.h"
#include "mocap/positioning/uwb.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (std::string_view line : mocap::fuzz::Lines(data, size)) {
    mocap::positioning::UwbPosition p;
    mocap::positioning::ParseUwbLine(line, &p);
  }
  return 0;
}
