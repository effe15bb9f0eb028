#pragma once
// Linux IIO (industrial I/O) buffered capture, the pure part: the scan elements a driver exposes
// in sysfs and the byte layout of one scan in /dev/iio:deviceN.
//
// Each enabled channel has scan_elements/<name>_index (its order in the scan) and <name>_type, e.g.
// "le:s16/16>>0" (endianness le|be, signed s|unsigned u, used bits / storage bits, right shift).
// A scan is the enabled channels in index order, each at an offset aligned to its storage size,
// the whole scan padded to the largest storage size. value = (raw >> shift, sign-extended over the
// used bits + offset) * scale, with <type>_scale / <name>_scale and _offset from the device folder.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace mocap::sensor {

struct IioChannelType {
  bool big_endian = false, is_signed = true;
  int bits = 16, storage_bits = 16, shift = 0, repeat = 1;
};

/// Parses a scan element type ("le:s16/16>>0", "be:u12/16>>4", "le:s64/64>>0", "le:s16/16X3>>0").
/// False for anything else.
bool ParseIioType(std::string_view text, IioChannelType* out);

struct IioChannel {
  std::string name;    // e.g. in_accel_x, in_anglvel_y, in_magn_z, in_timestamp
  int index = 0;
  IioChannelType type;
  double scale = 1, offset = 0;
  size_t byte_offset = 0;  // in the scan (ComputeLayout)
};

/// Sorts by index and sets each channel's byte_offset; returns the scan size in bytes. Throws
/// std::invalid_argument for duplicate indexes or storage other than 8/16/32/64 bits.
size_t ComputeIioLayout(std::vector<IioChannel>* channels);

/// One channel's value from a scan (its bytes at byte_offset), in the channel's unit after scale.
double DecodeIioChannel(const IioChannel& c, const uint8_t* scan);
/// The raw integer (after shift and sign extension, before offset and scale).
int64_t DecodeIioRaw(const IioChannel& c, const uint8_t* scan);

}  // namespace mocap::sensor
