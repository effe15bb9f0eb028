// Linux IIO scan elements: type strings, the scan layout (alignment, padding) and decoding with
// endianness, sign, used bits, shift, scale and offset, on bytes laid out as drivers produce them.
#include "mocap/sensor/iio.h"

#include <gtest/gtest.h>

#include <cstring>

namespace mocap::sensor {
namespace {

TEST(Iio, TypeStrings) {
  IioChannelType t;
  ASSERT_TRUE(ParseIioType("le:s16/16>>0", &t));
  EXPECT_FALSE(t.big_endian);
  EXPECT_TRUE(t.is_signed);
  EXPECT_EQ(t.bits, 16);
  ASSERT_TRUE(ParseIioType("be:u12/16>>4", &t));
  EXPECT_TRUE(t.big_endian);
  EXPECT_FALSE(t.is_signed);
  EXPECT_EQ(t.bits, 12);
  EXPECT_EQ(t.shift, 4);
  ASSERT_TRUE(ParseIioType("le:s64/64>>0", &t));
  ASSERT_TRUE(ParseIioType("le:s16/16X3>>0", &t));
  EXPECT_EQ(t.repeat, 3);
  for (const char* bad : {"", "le:s16", "xx:s16/16>>0", "le:q16/16>>0", "le:s17/16>>0", "le:s16/24>>0",
                          "le:s12/16>>8", "le:s16/16>>", "le:s16/16>>-1", "le:s16/16X0>>0"})
    EXPECT_FALSE(ParseIioType(bad, &t)) << bad;
}

TEST(Iio, LayoutAlignsEachChannelAndPadsTheScan) {
  // An MPU-9250-like buffer: accel x,y,z (s16), anglvel x,y,z (s16), timestamp (s64).
  std::vector<IioChannel> ch;
  const char* names[] = {"in_accel_x", "in_accel_y", "in_accel_z", "in_anglvel_x", "in_anglvel_y", "in_anglvel_z"};
  for (int i = 0; i < 6; ++i) {
    IioChannel c;
    c.name = names[i];
    c.index = 5 - i;  // the sysfs order is not the index order
    ASSERT_TRUE(ParseIioType("be:s16/16>>0", &c.type));
    ch.push_back(c);
  }
  IioChannel ts;
  ts.name = "in_timestamp";
  ts.index = 6;
  ASSERT_TRUE(ParseIioType("le:s64/64>>0", &ts.type));
  ch.push_back(ts);
  EXPECT_EQ(ComputeIioLayout(&ch), 24u);  // 12 bytes of s16, the timestamp aligned to 16, 8 bytes
  EXPECT_EQ(ch[0].name, "in_anglvel_z");  // index 0
  EXPECT_EQ(ch[5].byte_offset, 10u);
  EXPECT_EQ(ch[6].byte_offset, 16u);
  // Decode: in_accel_x (index 5, offset 10) = 0xFF38 = -200 big-endian; scale 0.000598 m/s^2.
  uint8_t scan[24] = {};
  scan[10] = 0xFF;
  scan[11] = 0x38;
  const int64_t t = 1797000000123456789;
  std::memcpy(scan + 16, &t, 8);  // (this machine is little-endian, as the driver's le type says)
  ch[5].scale = 0.000598;
  EXPECT_EQ(DecodeIioRaw(ch[5], scan), -200);
  EXPECT_NEAR(DecodeIioChannel(ch[5], scan), -200 * 0.000598, 1e-12);
  EXPECT_EQ(DecodeIioRaw(ch[6], scan), t);
  // Duplicate indexes are an error.
  ch[1].index = ch[0].index;
  EXPECT_THROW(ComputeIioLayout(&ch), std::invalid_argument);
}

TEST(Iio, UsedBitsShiftSignAndOffset) {
  IioChannel c;
  ASSERT_TRUE(ParseIioType("le:s12/16>>4", &c.type));  // a 12-bit ADC left-justified in 16 bits
  c.scale = 2.0;
  c.offset = 10;
  std::vector<IioChannel> v = {c};
  EXPECT_EQ(ComputeIioLayout(&v), 2u);
  uint8_t b[2];
  const uint16_t word = static_cast<uint16_t>((0xF80u << 4) | 0xF);  // -128 in 12 bits, junk below
  b[0] = static_cast<uint8_t>(word & 0xFF);
  b[1] = static_cast<uint8_t>(word >> 8);
  EXPECT_EQ(DecodeIioRaw(v[0], b), -128);
  EXPECT_DOUBLE_EQ(DecodeIioChannel(v[0], b), (-128 + 10) * 2.0);
  ASSERT_TRUE(ParseIioType("le:u12/16>>4", &v[0].type));
  EXPECT_EQ(DecodeIioRaw(v[0], b), 0xF80);
}

}  // namespace
}  // namespace mocap::sensor
