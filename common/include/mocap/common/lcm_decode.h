#pragma once
// Decoding LCM messages safely. lcm-gen's C++ decoders throw std::length_error for a string whose
// length field is 0 or negative (they assign len - 1 bytes), so a malformed message would escape
// from a callback (LCM's typed subscriptions decode inside the C dispatcher: std::terminate).
// Every process decodes through this, in raw-buffer handlers, and counts a false as malformed.
//
// The generated decoders are also hardened where they are made (cmake/LcmHarden.cmake): a string
// length below 1 and an array count below 0 or beyond the bytes left are refused. With the size
// bound here (256 MiB, the log reader's largest event), an array count is then below 2^28 and
// lcm_coretypes.h's `count * sizeof(element)` cannot overflow its int.
#include <cstddef>
#include <cstdint>
#include <exception>

namespace mocap {

/// Largest message DecodeLcm decodes, bytes.
constexpr size_t kMaxLcmMessage = size_t{1} << 28;

/// True when `data` holds a well-formed `Msg` (decoded into *m).
template <typename Msg>
bool DecodeLcm(Msg* m, const void* data, size_t size) noexcept {
  if (size > kMaxLcmMessage) return false;
  try {
    return m->decode(data, 0, static_cast<int>(size)) >= 0;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace mocap
