#include "mocap/sensor/iio.h"

#include <algorithm>
#include <set>
#include <stdexcept>

#include "mocap/common/number.h"

namespace mocap::sensor {

bool ParseIioType(std::string_view t, IioChannelType* out) {
  IioChannelType r;
  if (t.size() < 4 || t[2] != ':') return false;
  if (t.substr(0, 2) == "le") r.big_endian = false;
  else if (t.substr(0, 2) == "be") r.big_endian = true;
  else return false;
  t.remove_prefix(3);
  if (t.empty() || (t[0] != 's' && t[0] != 'u')) return false;
  r.is_signed = t[0] == 's';
  t.remove_prefix(1);
  const size_t slash = t.find('/');
  if (slash == std::string_view::npos || !ParseInteger(t.substr(0, slash), &r.bits)) return false;
  t.remove_prefix(slash + 1);
  size_t end = t.find_first_of("X>");
  if (!ParseInteger(t.substr(0, end), &r.storage_bits)) return false;
  t.remove_prefix(end == std::string_view::npos ? t.size() : end);
  if (!t.empty() && t[0] == 'X') {  // repeat count
    t.remove_prefix(1);
    end = t.find('>');
    if (!ParseInteger(t.substr(0, end), &r.repeat) || r.repeat < 1 || r.repeat > 16) return false;
    t.remove_prefix(end == std::string_view::npos ? t.size() : end);
  }
  if (t.size() < 3 || t.substr(0, 2) != ">>" || !ParseInteger(t.substr(2), &r.shift)) return false;
  const int sb = r.storage_bits;
  if (sb != 8 && sb != 16 && sb != 32 && sb != 64) return false;
  if (r.bits < 1 || r.bits > sb || r.shift < 0 || r.shift + r.bits > sb) return false;
  *out = r;
  return true;
}

size_t ComputeIioLayout(std::vector<IioChannel>* channels) {
  std::sort(channels->begin(), channels->end(), [](const IioChannel& a, const IioChannel& b) { return a.index < b.index; });
  std::set<int> seen;
  size_t at = 0, largest = 1;
  for (IioChannel& c : *channels) {
    if (!seen.insert(c.index).second) throw std::invalid_argument("iio: two channels with index " + std::to_string(c.index));
    const size_t bytes = static_cast<size_t>(c.type.storage_bits / 8);
    if (bytes != 1 && bytes != 2 && bytes != 4 && bytes != 8) throw std::invalid_argument("iio: " + c.name + ": storage bits");
    at = (at + bytes - 1) / bytes * bytes;  // aligned to its own size
    c.byte_offset = at;
    at += bytes * static_cast<size_t>(c.type.repeat);
    largest = std::max(largest, bytes);
  }
  return (at + largest - 1) / largest * largest;
}

int64_t DecodeIioRaw(const IioChannel& c, const uint8_t* scan) {
  const int bytes = c.type.storage_bits / 8;
  const uint8_t* p = scan + c.byte_offset;
  uint64_t v = 0;
  for (int k = 0; k < bytes; ++k) {
    const uint8_t b = c.type.big_endian ? p[k] : p[bytes - 1 - k];
    v = (v << 8) | b;
  }
  v >>= c.type.shift;
  const int bits = c.type.bits;
  if (bits < 64) v &= (uint64_t{1} << bits) - 1;
  if (c.type.is_signed && bits < 64 && (v >> (bits - 1)) & 1) v |= ~((uint64_t{1} << bits) - 1);  // sign-extend
  return static_cast<int64_t>(v);
}

double DecodeIioChannel(const IioChannel& c, const uint8_t* scan) {
  return (static_cast<double>(DecodeIioRaw(c, scan)) + c.offset) * c.scale;
}

}  // namespace mocap::sensor
