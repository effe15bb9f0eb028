// Every message type encodes and decodes without loss; one of them goes through a real LCM
// instance over memq://. Every field gets a distinct non-default value, so a field that did not
// survive changes the re-encoded bytes.
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <vector>

#include "mocap/body_posture_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/marg_raw_sample_t.hpp"
#include "mocap/marg_sample_t.hpp"
#include "mocap/node_status_t.hpp"
#include "mocap/root_fix_t.hpp"
#include "mocap/segment_orientation_t.hpp"
#include "mocap/sensor_health_t.hpp"
#include "mocap/wearer_health_t.hpp"

namespace {

template <class T>
T RoundTrip(const T& in) {
  const int n = in.getEncodedSize();
  std::vector<uint8_t> buf(n), again(n);
  EXPECT_EQ(in.encode(buf.data(), 0, n), n);
  T out;
  EXPECT_EQ(out.decode(buf.data(), 0, n), n);
  EXPECT_EQ(out.getEncodedSize(), n);
  EXPECT_EQ(out.encode(again.data(), 0, n), n);
  EXPECT_EQ(buf, again);
  // A truncated buffer is rejected, not read past.
  T cut;
  EXPECT_LT(cut.decode(buf.data(), 0, n - 1), 0);
  return out;
}

TEST(LcmTypes, MargSample) {
  mocap::marg_sample_t m;
  m.utime = 1700000000123456;
  m.seq = 42;
  m.sensor_id = "imu-0007";
  m.wearer = "alice";
  m.segment = mocap::body_posture_t::SEG_L_FOREARM;
  for (int i = 0; i < 3; ++i) {
    m.gyro[i] = 0.1 * (i + 1);
    m.accel[i] = -9.81 + i;
    m.mag[i] = 20.0 + i;
  }
  m.temperature = 31.5f;
  m.flags = mocap::marg_sample_t::FLAG_ACCEL_SATURATED | mocap::marg_sample_t::FLAG_GAP_BEFORE;
  const auto o = RoundTrip(m);
  EXPECT_EQ(o.sensor_id, "imu-0007");
  EXPECT_EQ(o.mag[2], 22.0);
  EXPECT_EQ(o.flags, 2 | 64);
  m.mag[0] = NAN;  // "no magnetometer" survives
  EXPECT_TRUE(std::isnan(RoundTrip(m).mag[0]));
}

TEST(LcmTypes, MargRawSample) {
  mocap::marg_raw_sample_t m;
  m.utime = 5;
  m.seq = 6;
  m.sensor_id = "s";
  m.wearer = "w";
  m.segment = 3;
  for (int i = 0; i < 3; ++i) {
    m.gyro[i] = -32768 + i;
    m.accel[i] = 32767 - i;
    m.mag[i] = i == 2 ? mocap::marg_raw_sample_t::MAG_ABSENT : 100 * i;
  }
  m.temperature = -4.0f;
  m.device_time = 123456789;
  m.flags = 1;
  EXPECT_EQ(RoundTrip(m).mag[2], mocap::marg_raw_sample_t::MAG_ABSENT);
}

TEST(LcmTypes, SensorHealth) {
  mocap::sensor_health_t h;
  h.utime = 1;
  h.sensor_id = "imu";
  h.wearer = "bob";
  h.segment = 14;
  h.source = "serial:/dev/ttyUSB0";
  h.state = mocap::sensor_health_t::STATE_REOPENING;
  h.rate_nominal_hz = 100;
  h.rate_achieved_hz = 99.5f;
  h.jitter_us = 12.5f;
  h.samples_published = 1000;
  h.samples_dropped = 3;
  h.malformed_input = 4;
  h.saturated_samples = 5;
  h.mag_flips = 6;
  h.reopens = 7;
  h.last_gap_us = 8;
  h.last_error = "device vanished";
  EXPECT_EQ(RoundTrip(h).last_error, "device vanished");
}

TEST(LcmTypes, SegmentOrientation) {
  mocap::segment_orientation_t s;
  s.utime = 9;
  s.wearer = "c";
  s.segment = 2;
  s.sensor_id = "x";
  for (int i = 0; i < 4; ++i) {
    s.q_ws[i] = 0.5;
    s.q_wsensor[i] = i == 0 ? 1.0 : 0.0;
  }
  for (int i = 0; i < 3; ++i) s.gyro_bias[i] = 1e-3 * i;
  s.flags = mocap::segment_orientation_t::FLAG_REST | mocap::segment_orientation_t::FLAG_6D;
  EXPECT_EQ(RoundTrip(s).flags, 9);
}

TEST(LcmTypes, BodyPosture) {
  mocap::body_posture_t p;
  p.utime = 10;
  p.publish_utime = 11;
  p.seq = 12;
  p.wearer = "d";
  for (int s = 0; s < mocap::body_posture_t::NUM_SEGMENTS; ++s) {
    for (int i = 0; i < 4; ++i) p.q_ws[s][i] = s + 0.1 * i;
    for (int i = 0; i < 3; ++i) {
      p.p_w_inboard[s][i] = s * 0.01 + i;
      p.p_w_outboard[s][i] = -s * 0.01 - i;
    }
    p.segment_state[s] = s % 4;
    p.segment_age_us[s] = 1000 * s;
  }
  for (int i = 0; i < 3; ++i) {
    p.p_w_root[i] = 1000.5 + i;
    p.root_sigma[i] = 0.02;
  }
  p.root_state = mocap::body_posture_t::ROOT_EXTRAPOLATED;
  p.flags = 0;
  const auto o = RoundTrip(p);
  EXPECT_EQ(o.q_ws[14][3], 14.3);
  EXPECT_EQ(o.segment_age_us[7], 7000);
}

TEST(LcmTypes, RootFix) {
  mocap::root_fix_t f;
  f.utime = 13;
  f.receive_utime = 14;
  f.wearer = "e";
  f.source = "nmea";
  f.fix_type = mocap::root_fix_t::FIX_RTK_FIXED;
  f.latitude_deg = 52.5200123456789;
  f.longitude_deg = 13.4049876543210;
  f.height_m = 34.5;
  for (int i = 0; i < 3; ++i) {
    f.p_local[i] = 1234.567 + i;
    f.sigma_local[i] = 0.02 * (i + 1);
    f.v_local[i] = 1.5 - i;
    f.lever_arm[i] = 0.1 * i;
  }
  f.age_s = 0.05f;
  f.dgps_age_s = 1.2f;
  f.dgps_station = 17;
  f.num_satellites = 14;
  f.hdop = 0.8f;
  f.antenna_segment = mocap::body_posture_t::SEG_HEAD;
  EXPECT_EQ(RoundTrip(f).latitude_deg, 52.5200123456789);  // double precision end to end
}

TEST(LcmTypes, CommandAndAck) {
  mocap::command_t c;
  c.utime = 15;
  c.command_id = 16;
  c.wearer = "";
  c.command = mocap::command_t::CMD_CAPTURE_REFERENCE_POSE;
  c.argument = "arg";
  EXPECT_EQ(RoundTrip(c).command, 1);
  mocap::command_ack_t a;
  a.utime = 17;
  a.command_id = 16;
  a.node = "fusiond";
  a.wearer = "alice";
  a.ok = true;
  a.message = "captured 15 segments";
  EXPECT_TRUE(RoundTrip(a).ok);
}

TEST(LcmTypes, WearerHealth) {
  mocap::wearer_health_t h;
  h.utime = 18;
  h.wearer = "f";
  for (int s = 0; s < 15; ++s) {
    h.segment_state[s] = 1;
    h.segment_rate_hz[s] = 100.0f - s;
    h.segment_age_ms[s] = s;
  }
  h.samples_received = 19;
  h.samples_lost = 20;
  h.samples_duplicate = 21;
  h.samples_out_of_order = 22;
  h.samples_malformed = 23;
  h.latency_p50_ms = 0.1f;
  h.latency_p99_ms = 0.9f;
  h.posture_rate_hz = 100;
  h.root_state = 1;
  EXPECT_EQ(RoundTrip(h).segment_rate_hz[14], 86.0f);
}

TEST(LcmTypes, NodeStatusWithVariableArrays) {
  mocap::node_status_t n;
  n.utime = 24;
  n.node = "positiond";
  n.pid = 4242;
  n.state = 1;
  n.num_counters = 3;
  n.counter_names = {"nmea_bad_checksum", "fixes", "gpsd_reconnects"};
  n.counter_values = {2, 1000, 1};
  n.last_error = "";
  const auto o = RoundTrip(n);
  ASSERT_EQ(o.counter_names.size(), 3u);
  EXPECT_EQ(o.counter_names[2], "gpsd_reconnects");
  EXPECT_EQ(o.counter_values[1], 1000);
}

class Receiver {
 public:
  void Handle(const lcm::ReceiveBuffer*, const std::string& channel, const mocap::marg_sample_t* m) {
    channels.push_back(channel);
    seqs.push_back(m->seq);
  }
  std::vector<std::string> channels;
  std::vector<int64_t> seqs;
};

TEST(LcmTypes, PublishAndReceiveOverMemq) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  Receiver r;
  lcm.subscribe("MOCAP/alice/.*/MARG", &Receiver::Handle, &r);
  mocap::marg_sample_t m;
  m.sensor_id = "s";
  m.wearer = "alice";
  for (int i = 0; i < 5; ++i) {
    m.seq = i;
    lcm.publish(i % 2 ? "MOCAP/alice/head/MARG" : "MOCAP/bob/head/MARG", &m);
  }
  while (lcm.handleTimeout(0) > 0) {
  }
  EXPECT_EQ(r.seqs, (std::vector<int64_t>{1, 3}));
}

}  // namespace
