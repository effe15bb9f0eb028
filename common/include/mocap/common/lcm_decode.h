#pragma once
// Decoding LCM messages safely. lcm-gen's C++ decoders throw std::length_error for a string whose
// length field is 0 or negative (they assign len - 1 bytes), so a malformed message would escape
// from a callback (LCM's typed subscriptions decode inside the C dispatcher: std::terminate).
// Every process decodes through this, in raw-buffer handlers, and counts a false as malformed.
#include <cstddef>
#include <exception>

namespace mocap {

/// True when `data` holds a well-formed `Msg` (decoded into *m).
template <typename Msg>
bool DecodeLcm(Msg* m, const void* data, size_t size) noexcept {
  try {
    return m->decode(data, 0, static_cast<int>(size)) >= 0;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace mocap
