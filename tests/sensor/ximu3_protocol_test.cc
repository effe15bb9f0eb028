// The x-IMU3 data messages: the real recording's samples (tests/data/xio_lower_body) sent as the
// device would (ASCII and binary, byte-stuffed), in random chunks, with garbage, a truncated
// message, a bad escape, a wrong length and an overlong run between them.
#include "mocap/sensor/ximu3_protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "mocap/io/line_reader.h"
#include "mocap/sensor/xio_recording.h"

namespace mocap::sensor {
namespace {

std::vector<Ximu3Message> RecordingMessages() {
  const std::string dir = std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body/Left Foot 64F0EBCE (UDP)";
  const XioRecording r = ParseXioRecording(io::ReadFile(dir + "/Inertial.csv.gz"), "", io::ReadFile(dir + "/Quaternion.csv.gz"), dir);
  std::vector<Ximu3Message> out;
  for (const auto& s : r.samples) {
    Ximu3Message m{};
    m.kind = Ximu3Message::kInertial;
    m.t_us = s.t_us;
    m.a = s.gyro * (180 / M_PI);
    m.b = s.accel / 9.80665;
    out.push_back(m);
    Ximu3Message q{};
    q.kind = Ximu3Message::kQuaternion;
    q.t_us = s.t_us;
    q.q = *s.q_ahrs;
    out.push_back(q);
  }
  return out;
}

std::vector<Ximu3Message> FeedInChunks(Ximu3Decoder* d, const std::string& bytes, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<size_t> chunk(1, 97);
  std::vector<Ximu3Message> got;
  for (size_t at = 0; at < bytes.size();) {
    const size_t n = std::min(chunk(rng), bytes.size() - at);
    for (auto& m : d->Feed(reinterpret_cast<const uint8_t*>(bytes.data()) + at, n)) got.push_back(m);
    at += n;
  }
  return got;
}

TEST(Ximu3Protocol, BinaryAndAsciiMessagesOfARealRecordingInAnyChunking) {
  const auto msgs = RecordingMessages();
  ASSERT_GT(msgs.size(), 1800u);
  for (bool binary : {true, false}) {
    SCOPED_TRACE(binary ? "binary" : "ascii");
    std::string stream;
    for (const auto& m : msgs) stream += binary ? EncodeXimu3Binary(m) : EncodeXimu3Ascii(m);
    Ximu3Decoder d;
    const auto got = FeedInChunks(&d, stream, binary ? 1 : 2);
    ASSERT_EQ(got.size(), msgs.size());
    EXPECT_EQ(d.counters().malformed, 0);
    for (size_t i = 0; i < msgs.size(); ++i) {
      ASSERT_EQ(got[i].kind, msgs[i].kind);
      ASSERT_EQ(got[i].t_us, msgs[i].t_us);
      ASSERT_EQ(got[i].binary, binary);
      const double tol = binary ? 1e-4 : 1e-6;  // float32 / 6 decimals
      if (msgs[i].kind == Ximu3Message::kInertial) {
        EXPECT_NEAR(got[i].a.y, msgs[i].a.y, tol * std::max(1.0, std::fabs(msgs[i].a.y)));
        EXPECT_NEAR(got[i].b.z, msgs[i].b.z, tol);
      } else {
        EXPECT_NEAR(got[i].q.w, msgs[i].q.w, tol);
      }
    }
  }
}

TEST(Ximu3Protocol, StuffedBytesGarbageTruncationAndOverlongRuns) {
  // A binary message whose payload holds 0x0A and 0xDB bytes: they travel escaped.
  Ximu3Message m{};
  m.kind = Ximu3Message::kMagnetometer;
  m.t_us = 0x0A0ADBDB0A;  // timestamp bytes 0x0A and 0xDB
  m.a = {0.5, -0.25, 1.0};
  const std::string good = EncodeXimu3Binary(m);
  EXPECT_NE(good.find("\xDB\xDC"), std::string::npos);
  EXPECT_NE(good.find("\xDB\xDD"), std::string::npos);
  std::string s;
  s += "garbage without a line feed then one\n";                   // other (not an id)
  s += good.substr(0, good.size() / 2) + "\n";                       // truncated: wrong length
  s += std::string("\x80\x49\xDB\x01\n", 5);                         // a bad escape
  s += "I,12,1,2,3\n";                                               // ASCII with too few values
  s += "I,-5,1,2,3,4,5,6\n";                                         // a negative timestamp
  s += "M,100,nan,0,0\n";                                            // NaN
  s += std::string(3000, 'x');                                       // overlong, no line feed
  s += "\n";
  s += good;                                                         // and then a good one
  s += "M,200,0.1,0.2,0.3\r\n";
  s += "A,1,2\n";                                                    // another message type
  Ximu3Decoder d;
  const auto got = FeedInChunks(&d, s, 3);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].t_us, m.t_us);
  EXPECT_FLOAT_EQ(static_cast<float>(got[0].a.y), -0.25f);
  EXPECT_EQ(got[1].t_us, 200);
  EXPECT_EQ(d.counters().malformed, 6);  // truncated, bad escape, few values, negative, NaN, overlong
  EXPECT_EQ(d.counters().other, 2);      // the garbage line and the 'A' message
  EXPECT_EQ(d.counters().messages, 2);
}

}  // namespace
}  // namespace mocap::sensor
