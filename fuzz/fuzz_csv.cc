// CSV fields and numbers (common/csv.h: what mocap-filter, the replay source and the calibration
// tools read): the first byte says how many numbers a line must hold.
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "mocap/common/csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const int n = data[0] % 16;
  const auto lines = mocap::fuzz::Lines(data + 1, size - 1);
  for (std::string_view line : lines) {
    mocap::csv::Split(line);
    double v[16];
    std::string error;
    mocap::csv::ParseNumbers(line, n, v, &error);
  }
  if (!lines.empty()) mocap::csv::HeaderIndex(lines[0], {"t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"});
  return 0;
}
