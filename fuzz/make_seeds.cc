// Writes the seed corpora of the fuzz harnesses into DIR/<harness>/: real encodings of every LCM
// message type, LCM multicast datagrams (short and fragmented), a small LCM log, $MARG and raw
// CSV lines, a calibration file; the text formats that have real files in the tree (NMEA logs,
// site configurations, a BVH clip) are copied by fuzz/run.sh.
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "mocap/body_posture_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/io/lcm_log.h"
#include "mocap/marg_raw_sample_t.hpp"
#include "mocap/marg_sample_t.hpp"
#include "mocap/node_status_t.hpp"
#include "mocap/root_fix_t.hpp"
#include "mocap/segment_orientation_t.hpp"
#include "mocap/sensor/calibration.h"
#include "mocap/sensor/line_protocol.h"
#include "mocap/sensor_health_t.hpp"
#include "mocap/wearer_health_t.hpp"

namespace {

std::string g_dir;

void Write(const std::string& harness, const std::string& name, const std::vector<uint8_t>& bytes) {
  const std::string d = g_dir + "/" + harness;
  mkdir(d.c_str(), 0755);
  std::ofstream(d + "/" + name, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                          static_cast<std::streamsize>(bytes.size()));
}
void WriteText(const std::string& harness, const std::string& name, const std::string& text) {
  Write(harness, name, std::vector<uint8_t>(text.begin(), text.end()));
}

template <typename Msg>
std::vector<uint8_t> Encode(const Msg& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}
template <typename Msg>
void Seed(int type, const Msg& m) {
  std::vector<uint8_t> b = {static_cast<uint8_t>(type)};
  const auto e = Encode(m);
  b.insert(b.end(), e.begin(), e.end());
  Write("fuzz_lcm_decode", "type" + std::to_string(type), b);
}

void Put(std::vector<uint8_t>& b, uint32_t v, int bytes) {
  for (int k = bytes - 1; k >= 0; --k) b.push_back(static_cast<uint8_t>(v >> (8 * k)));
}
// A record of fuzz_udpm's input: [length 2][sender 1][time step 1][datagram].
void Record(std::vector<uint8_t>& out, uint8_t sender, const std::vector<uint8_t>& dgram) {
  Put(out, static_cast<uint32_t>(dgram.size()), 2);
  out.push_back(sender);
  out.push_back(1);
  out.insert(out.end(), dgram.begin(), dgram.end());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: mocap-fuzz-seeds DIR\n");
    return 2;
  }
  g_dir = argv[1];
  mkdir(g_dir.c_str(), 0755);
  mocap::marg_sample_t m{};
  m.utime = 1700000000000000;
  m.seq = 7;
  m.sensor_id = "imu-1";
  m.wearer = "ann";
  m.segment = 0;
  m.gyro[0] = 0.1, m.accel[2] = -9.81, m.mag[0] = 20;
  Seed(0, m);
  mocap::marg_raw_sample_t r{};
  r.sensor_id = "imu-1";
  r.wearer = "ann";
  Seed(1, r);
  mocap::body_posture_t p{};
  p.wearer = "ann";
  for (auto& q : p.q_ws) q[0] = 1;
  Seed(2, p);
  mocap::command_t c{};
  c.wearer = "ann";
  c.command = mocap::command_t::CMD_CAPTURE_REFERENCE_POSE;
  c.argument = "90";
  Seed(3, c);
  mocap::command_ack_t a{};
  a.node = "fusiond";
  a.wearer = "ann";
  a.message = "ok";
  Seed(4, a);
  mocap::node_status_t n{};
  n.node = "fusiond";
  n.num_counters = 2;
  n.counter_names = {"a", "b"};
  n.counter_values = {1, 2};
  Seed(5, n);
  mocap::root_fix_t f{};
  f.wearer = "ann";
  f.source = "gpsd";
  Seed(6, f);
  mocap::segment_orientation_t o{};
  o.wearer = "ann";
  o.sensor_id = "imu-1";
  Seed(7, o);
  mocap::sensor_health_t h{};
  h.sensor_id = "imu-1";
  h.wearer = "ann";
  h.source = "sim";
  Seed(8, h);
  mocap::wearer_health_t w{};
  w.wearer = "ann";
  Seed(9, w);

  // Multicast: a short message, then a message in three fragments from another sender.
  const std::vector<uint8_t> marg = Encode(m);
  std::vector<uint8_t> udpm, dg;
  Put(dg, 0x4c433032, 4);
  Put(dg, 1, 4);
  const std::string ch = "MOCAP/ann/pelvis/MARG";
  dg.insert(dg.end(), ch.begin(), ch.end());
  dg.push_back(0);
  dg.insert(dg.end(), marg.begin(), marg.end());
  Record(udpm, 0, dg);
  std::vector<uint8_t> big(600);
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<uint8_t>(i);
  for (uint32_t k = 0; k < 3; ++k) {
    std::vector<uint8_t> fr;
    Put(fr, 0x4c433033, 4);
    Put(fr, 2, 4);
    Put(fr, 600, 4);
    Put(fr, k * 200, 4);
    Put(fr, k, 2);
    Put(fr, 3, 2);
    if (k == 0) {
      fr.insert(fr.end(), {'B', 'I', 'G', 0});
    }
    fr.insert(fr.end(), big.begin() + k * 200, big.begin() + (k + 1) * 200);
    Record(udpm, 1, fr);
  }
  Write("fuzz_udpm", "short_and_fragmented", udpm);

  // A small LCM log.
  const std::string log = g_dir + "/small.lcmlog";
  {
    mocap::io::LcmLogWriter wr(log);
    for (int i = 0; i < 3; ++i) wr.Write(ch, 1700000000000000 + i * 10000, marg.data(), marg.size());
    wr.Write("MOCAP/ann/POSTURE", 1700000000030000, Encode(p).data(), Encode(p).size());
    wr.Close();
  }
  std::ifstream in(log, std::ios::binary);
  Write("fuzz_lcm_log", "small", std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {}));
  std::remove(log.c_str());

  // $MARG and raw CSV lines.
  mocap::sensor::RawSample s;
  s.device_time_us = 123456;
  s.gyro[0] = 12, s.accel[2] = -2048, s.mag[1] = 300;
  WriteText("fuzz_marg_line", "lines", mocap::sensor::FormatMargLine(s) + "\r\n" + mocap::sensor::FormatRawCsvLine(s) + "\n");
  WriteText("fuzz_uwb", "lines",
            "DIST,3,AN0,1151,5.00,8.00,2.25,6.48,AN1,0CA8,0.00,0.00,2.25,4.54,AN2,111C,5.00,0.00,2.25,3.08,"
            "POS,2.55,2.01,1.56,97\r\nPOS,-1.25,10.5,0.80,64\ndwm> lec\n");
  WriteText("fuzz_csv", "broad", std::string(1, static_cast<char>(10)) +
                                     "t,gx,gy,gz,ax,ay,az,mx,my,mz\n0.01,0.1,0.2,0.3,0,0,9.81,20,1,45\n1e-3,nan,inf,-0,1,2,3,4,5,6\n");
  WriteText("fuzz_calibration", "nominal",
            mocap::sensor::FormatCalibration(mocap::sensor::Calibration::Nominal(mocap::sensor::CountScale{}, "imu-7")));
  return 0;
}
