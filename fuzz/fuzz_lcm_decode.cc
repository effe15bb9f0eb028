// Every LCM message type's decoder (through DecodeLcm, as every process decodes): the first byte
// picks the type, the rest is the encoded message. A message that decodes must encode back to
// the same bytes (lcm-gen's encoding is canonical) and decode again.
#include <algorithm>
#include <vector>

#include "fuzz_support.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/lcm_decode.h"
#include "mocap/marg_raw_sample_t.hpp"
#include "mocap/marg_sample_t.hpp"
#include "mocap/node_status_t.hpp"
#include "mocap/root_fix_t.hpp"
#include "mocap/segment_orientation_t.hpp"
#include "mocap/sensor_health_t.hpp"
#include "mocap/wearer_health_t.hpp"

namespace {

template <typename Msg>
void RoundTrip(const uint8_t* data, size_t size) {
  Msg m;
  if (!mocap::DecodeLcm(&m, data, size)) return;
  const int n = m.getEncodedSize();
  if (n < 0 || static_cast<size_t>(n) > size) mocap::fuzz::Finding("encoded size larger than the input it came from");
  std::vector<uint8_t> buf(static_cast<size_t>(n));
  // lcm-gen encodes a string up to its first NUL (strlen) while it decoded all of it, so a string
  // with a NUL inside encodes shorter: what is encoded must still decode, and encode the same.
  const int e = m.encode(buf.data(), 0, n);
  if (e < 0 || e > n) mocap::fuzz::Finding("encode failed on a decoded message");
  buf.resize(static_cast<size_t>(e));
  Msg again;
  if (!mocap::DecodeLcm(&again, buf.data(), buf.size())) mocap::fuzz::Finding("re-encoded message does not decode");
  std::vector<uint8_t> buf2(static_cast<size_t>(again.getEncodedSize()));
  const int e2 = again.encode(buf2.data(), 0, static_cast<int>(buf2.size()));
  if (e2 != e || !std::equal(buf.begin(), buf.end(), buf2.begin())) mocap::fuzz::Finding("decode/encode is not stable");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t* p = data + 1;
  const size_t n = size - 1;
  switch (data[0] % 10) {
    case 0: RoundTrip<mocap::marg_sample_t>(p, n); break;
    case 1: RoundTrip<mocap::marg_raw_sample_t>(p, n); break;
    case 2: RoundTrip<mocap::body_posture_t>(p, n); break;
    case 3: RoundTrip<mocap::command_t>(p, n); break;
    case 4: RoundTrip<mocap::command_ack_t>(p, n); break;
    case 5: RoundTrip<mocap::node_status_t>(p, n); break;
    case 6: RoundTrip<mocap::root_fix_t>(p, n); break;
    case 7: RoundTrip<mocap::segment_orientation_t>(p, n); break;
    case 8: RoundTrip<mocap::sensor_health_t>(p, n); break;
    default: RoundTrip<mocap::wearer_health_t>(p, n); break;
  }
  return 0;
}
