#pragma once
// The x-io x-IMU3 data messages (pure: bytes in, messages out), as the device sends them over USB
// serial, UDP or TCP. Every message ends with a line feed (0x0A). ASCII messages start with their
// identifier character: "I,<timestamp us>,<gyro x,y,z deg/s>,<accel x,y,z g>", "M,<timestamp>,
// <x,y,z a.u.>", "Q,<timestamp>,<w,x,y,z>" (others are counted and skipped). Binary messages start
// with 0x80 + the identifier, then little-endian u64 timestamp and f32 values, then the line
// feed; inside a binary message the bytes 0x0A and 0xDB are sent escaped (0xDB 0xDC and 0xDB 0xDD),
// so a raw 0x0A always ends a message. A message longer than kMaxMessage, an unparsable ASCII
// line, a binary message of the wrong length or with a bad escape are malformed (counted); the
// decoder resynchronises at the next line feed.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mocap/common/quat.h"

namespace mocap::sensor {

struct Ximu3Message {
  enum Kind { kInertial, kMagnetometer, kQuaternion } kind;
  int64_t t_us = 0;  // device timestamp
  Vec3 a, b;         // inertial: gyro (deg/s), accel (g); magnetometer: a = field (a.u.)
  Quat q;            // quaternion
  bool binary = false;
};

struct Ximu3Counters {
  int64_t messages = 0, malformed = 0, other = 0, bytes = 0;
};

class Ximu3Decoder {
 public:
  static constexpr size_t kMaxMessage = 1024;
  /// Feeds bytes as they came; returns the messages completed.
  std::vector<Ximu3Message> Feed(const uint8_t* data, size_t n);
  const Ximu3Counters& counters() const { return c_; }

 private:
  void Complete(std::vector<Ximu3Message>* out);
  std::string buf_;
  bool overlong_ = false;
  Ximu3Counters c_;
};

/// The binary encoding of a message (for tests and the simulator of a device): id, stuffing, LF.
std::string EncodeXimu3Binary(const Ximu3Message& m);
std::string EncodeXimu3Ascii(const Ximu3Message& m);

}  // namespace mocap::sensor
