#pragma once
// Decoding LCM messages safely. lcm-gen's C++ decoders throw std::length_error for a string whose
// length field is 0 or negative (they assign len - 1 bytes), so a malformed message would escape
// from a callback (LCM's typed subscriptions decode inside the C dispatcher: std::terminate).
// And for a variable-length array they trust the count field: node_status_t's num_counters of
// 2^30 makes the decoder reserve gigabytes and (int overflow of count x 8 in lcm_coretypes.h) read
// past the buffer, a segfault (found by fuzz/fuzz_lcm_decode). Every process decodes through
// this, in raw-buffer handlers, and counts a false as malformed.
#include <cstddef>
#include <cstdint>
#include <exception>

namespace mocap {

class node_status_t;

namespace detail {
/// Checks before decoding that cannot be left to lcm-gen's code (true = safe to decode).
template <typename Msg>
struct DecodeGuard {
  static bool Ok(const void*, size_t) { return true; }
};
/// node_status_t: hash (8), utime (8), node (int32 length + bytes), pid (4), state (1), then
/// num_counters, which must be what the bytes left can hold (a name takes >= 5, a value 8).
template <>
struct DecodeGuard<node_status_t> {
  static int64_t I32(const uint8_t* p) {
    return static_cast<int32_t>(uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]});
  }
  static bool Ok(const void* data, size_t size) {
    const uint8_t* p = static_cast<const uint8_t*>(data);
    if (size < 20) return false;
    const int64_t len = I32(p + 16);
    if (len < 1 || static_cast<uint64_t>(len) > size) return false;
    const uint64_t at = 20 + static_cast<uint64_t>(len) + 5;
    if (at + 4 > size) return false;
    const int64_t n = I32(p + at);
    return n >= 0 && static_cast<uint64_t>(n) * 13 <= size - at - 4;
  }
};
}  // namespace detail

/// True when `data` holds a well-formed `Msg` (decoded into *m).
template <typename Msg>
bool DecodeLcm(Msg* m, const void* data, size_t size) noexcept {
  if (!detail::DecodeGuard<Msg>::Ok(data, size)) return false;
  try {
    return m->decode(data, 0, static_cast<int>(size)) >= 0;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace mocap
