#pragma once
// Clocks for the executables (libraries take time as an argument and never read a clock).
#include <cstdint>

namespace mocap::io {

int64_t NowUtime();     // CLOCK_REALTIME, microseconds since the Unix epoch
int64_t MonotonicUs();  // CLOCK_MONOTONIC, microseconds

}  // namespace mocap::io
