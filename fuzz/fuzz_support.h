#pragma once
// Helpers shared by the libFuzzer harnesses (fuzz/README.md).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <vector>

namespace mocap::fuzz {

/// The input cut into lines at '\n' (a trailing '\r' kept: the parsers must cope).
inline std::vector<std::string_view> Lines(const uint8_t* data, size_t size) {
  std::vector<std::string_view> out;
  const char* p = reinterpret_cast<const char*>(data);
  size_t start = 0;
  for (size_t i = 0; i <= size; ++i)
    if (i == size || p[i] == '\n') {
      out.emplace_back(p + start, i - start);
      start = i + 1;
    }
  return out;
}

/// An invariant of the code under test failed: a finding (libFuzzer saves the input).
[[noreturn]] inline void Finding(const char* what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what);
  std::abort();
}

}  // namespace mocap::fuzz
