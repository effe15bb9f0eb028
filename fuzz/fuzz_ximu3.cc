// x-IMU3 data messages from the network or a serial port (sensor::Ximu3Decoder): bytes in any
// chunking give the same messages; every message has finite values; every line feed ends at most
// one message, and the counters add up.
#include <algorithm>
#include <cmath>
#include <string>

#include "fuzz_support.h"
#include "mocap/sensor/ximu3_protocol.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocap::sensor::Ximu3Decoder whole, split;
  const auto a = whole.Feed(data, size);
  std::vector<mocap::sensor::Ximu3Message> b;
  const size_t step = size ? 1 + data[0] % 13 : 1;
  for (size_t at = 0; at < size; at += step) {
    const auto part = split.Feed(data + at, std::min(step, size - at));
    b.insert(b.end(), part.begin(), part.end());
  }
  if (a.size() != b.size()) mocap::fuzz::Finding("the chunking changed the messages");
  size_t lf = 0;
  for (size_t i = 0; i < size; ++i) lf += data[i] == 0x0A;
  const auto& c = whole.counters();
  if (static_cast<size_t>(c.messages + c.malformed + c.other) > lf) mocap::fuzz::Finding("more outcomes than line feeds");
  for (size_t i = 0; i < a.size(); ++i) {
    const auto& m = a[i];
    if (m.t_us != b[i].t_us) mocap::fuzz::Finding("the chunking changed a timestamp");
    if (!mocap::IsFinite(m.a) || !mocap::IsFinite(m.b) || !mocap::IsFinite(m.q) || m.t_us < 0)
      mocap::fuzz::Finding("a non-finite or negative message came out");
  }
  return 0;
}
