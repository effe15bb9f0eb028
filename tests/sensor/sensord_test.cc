// mocap-sensord as a real process: serial input through a pty (garbage, a pulled device), replay of
// a raw recording, configuration errors. The daemon publishes into an LCM log (file:// provider),
// which the test reads back.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <pty.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mocap/io/line_reader.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/sensor/calibration.h"
#include "mocap/sensor/xio_recording.h"
#include "mocap/sensor/ximu3_protocol.h"
#include "mocap/common/csv.h"
#include "mocap/sensor/xsens_export.h"
#include "mocap/sensor/line_protocol.h"
#include "mocap/sensor/motion.h"
#include "mocap/sensor/simulator.h"
#include "mocap/sensor_health_t.hpp"
#include "support/process.h"

namespace {

using namespace mocap;
using namespace std::chrono_literals;

std::string TempDir() {
  static std::string dir = [] {
    char tmpl[] = "/tmp/mocap_sensord_test_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return dir;
}

using test::Proc;
using test::Slurp;
using test::Wait;

Proc Spawn(const std::vector<std::string>& args, const std::string& name) {
  return test::Spawn(MOCAP_SENSORD_BIN, args, TempDir() + "/" + name + ".stderr");
}

struct Log {
  std::vector<marg_sample_t> samples;
  std::vector<sensor_health_t> health;
};

Log ReadLog(const std::string& path, const std::string& marg, const std::string& health) {
  Log out;
  lcm::LogFile log(path, "r");
  EXPECT_TRUE(log.good()) << path;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == marg) {
      marg_sample_t m;
      EXPECT_GE(m.decode(ev->data, 0, ev->datalen), 0);
      out.samples.push_back(m);
    } else if (ev->channel == health) {
      sensor_health_t h;
      EXPECT_GE(h.decode(ev->data, 0, ev->datalen), 0);
      out.health.push_back(h);
    }
  }
  return out;
}

// A simulated board printing the line protocol into a pty master.
class FakeBoard {
 public:
  FakeBoard() : motion_(FromEulerZYX({0.2, 0.1, 0.0})), sim_(motion_, Config()) {}
  static sensor::SimulatorConfig Config() {
    sensor::SimulatorConfig c;
    c.errors = sensor::ErrorModel::LowCostMems(3);
    return c;
  }
  // Opens a new pty and points `link` at its slave.
  void Plug(const std::string& link) {
    int slave = -1;
    char name[128];
    ASSERT_EQ(openpty(&master_, &slave, name, nullptr, nullptr), 0);
    fcntl(master_, F_SETFD, FD_CLOEXEC);  // the daemon must not hold the "cable" open
    termios t{};
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    // Kept open (not inherited) to see how much the daemon has not read yet (Drain).
    fcntl(slave, F_SETFD, FD_CLOEXEC);
    slave_ = slave;
    unlink(link.c_str());
    ASSERT_EQ(symlink(name, link.c_str()), 0);
    link_ = link;
  }
  // The cable pulled: the device node goes, as udev removes a USB adapter's. (Left in place, the
  // link named a pty number the kernel gives the next pty opened, another test's running beside
  // this one: the daemon "reopened" that and timed its gap from when it lost it again, 0.1 s.)
  void Pull() {
    unlink(link_.c_str());
    close(master_);
    master_ = -1;
    close(slave_);
    slave_ = -1;
  }
  // Waits (up to 20 s) until the daemon has read every byte written, so that it sees the pull
  // when it happens, not after a backlog of lines still queued in the pty.
  bool Drain() {
    for (int i = 0; i < 2000; ++i) {
      int n = 0;
      if (ioctl(slave_, FIONREAD, &n) != 0) return false;
      if (n == 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  void WriteSample() {
    const sensor::RawSample r = sim_.Sample(1e-6 * static_cast<double>(t_us_), 100);
    sensor::RawSample s = r;
    s.device_time_us = t_us_;
    Write(sensor::FormatMargLine(s));
    t_us_ += 10000;
    ++written_;
  }
  void Write(const std::string& bytes) { ASSERT_EQ(write(master_, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size())); }
  void SkipSamples(int n) { t_us_ += 10000LL * n; }
  int written() const { return written_; }
  ~FakeBoard() {
    if (master_ >= 0) close(master_);
    if (slave_ >= 0) close(slave_);
  }

 private:
  sensor::StaticMotion motion_;
  sensor::MargSimulator sim_;
  int master_ = -1, slave_ = -1;
  std::string link_;
  int64_t t_us_ = 1000000;
  int written_ = 0;
};

TEST(Sensord, SerialThroughAPtyWithGarbageAndAPulledDevice) {
  const std::string link = TempDir() + "/ttyMOCAP", log = TempDir() + "/serial.log";
  FakeBoard board;
  board.Plug(link);
  const Proc p = Spawn({"--source", "serial", "--device", link, "--calibration", "none", "--rate", "100",
                        "--lcm-url", "file://" + log + "?mode=w", "--set", "health_period=0.5",
                        "--set", "serial.reopen_max=0.2", "--duration", "15", "--wearer", "pty"},
                       "serial");
  ASSERT_TRUE(test::WaitUntilOpen(p.pid, link, 15)) << "the daemon never opened " << link;
  auto pace = [&](int n) {
    for (int i = 0; i < n; ++i) {
      board.WriteSample();
      std::this_thread::sleep_for(10ms);
    }
  };
  pace(100);
  // Garbage: 7 bad lines of every kind, and bytes without any line end (counted once).
  const std::vector<std::string> garbage = {
      "garbage\r\n", "$MARG,1,2,3*00\r\n", "$MARG,1,2,3,4,5,6,7,8,9,10,20.0*FF\r\n",
      sensor::FormatCommand("MARG,1,2,x,4,5,6,7,8,9,10,20.0"), sensor::FormatCommand("MARG,1,2,99999,4,5,6,7,8,9,10,1"),
      "$MARG,12345,1,2\r\n", std::string("\x00\x01\x02\xff\r\n", 6)};
  for (const auto& g : garbage) board.Write(g);
  pace(100);
  // Pull the device for ~1 s, once the daemon has read what was written; the board's clock
  // runs on (100 samples never arrive).
  ASSERT_TRUE(board.Drain()) << "the daemon did not read the port";
  board.Pull();
  std::this_thread::sleep_for(1000ms);
  board.SkipSamples(100);
  board.Plug(link);
  ASSERT_TRUE(test::WaitUntilOpen(p.pid, link, 15)) << "the daemon never reopened " << link;  // backoff <= 0.2 s
  pace(150);
  // The daemon runs 15 s (its own clock): the ~5 s of writes above fit with room for a loaded
  // machine (under the sanitizers a start-up alone took seconds and a 7 s run ended before the
  // reopen); it then exits by itself, which flushes its log.
  EXPECT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);

  const Log l = ReadLog(log, "MOCAP/pty/pelvis/MARG", "MOCAP/pty/pelvis/HEALTH");
  // Every valid line written while the port was open arrived, in order, numbered without gaps.
  EXPECT_EQ(static_cast<int>(l.samples.size()), board.written());
  for (size_t i = 0; i < l.samples.size(); ++i) ASSERT_EQ(l.samples[i].seq, static_cast<int64_t>(i));
  // The first sample after the reopen carries FLAG_GAP_BEFORE; uncalibrated samples say so.
  ASSERT_GT(l.samples.size(), 201u);
  EXPECT_TRUE(l.samples[200].flags & marg_sample_t::FLAG_GAP_BEFORE);
  EXPECT_FALSE(l.samples[199].flags & marg_sample_t::FLAG_GAP_BEFORE);
  EXPECT_TRUE(l.samples[0].flags & marg_sample_t::FLAG_UNCALIBRATED);
  // Health counters match what was injected.
  ASSERT_FALSE(l.health.empty());
  const sensor_health_t& h = l.health.back();
  EXPECT_EQ(h.malformed_input, static_cast<int64_t>(garbage.size()));
  EXPECT_EQ(h.samples_dropped, 100);
  EXPECT_EQ(h.samples_published, board.written());
  EXPECT_GE(h.reopens, 1);
  // The gap as the daemon timed it (wall clock: from the loss it saw to the reopen; 1.0-1.1 s
  // alone, a loaded machine delays either end), not a deadline: only that it spans most of the pull.
  std::printf("gap measured by the daemon: %.3f s (the pull: 1 s)\n", h.last_gap_us * 1e-6);
  EXPECT_GT(h.last_gap_us, 300000);
  EXPECT_LT(h.last_gap_us, 16000000);  // the pull (1 s) plus however long the reopen took (<= 15 s above)
  bool saw_reopening = false;
  for (const auto& x : l.health) saw_reopening |= x.state == sensor_health_t::STATE_REOPENING;
  EXPECT_TRUE(saw_reopening);
  EXPECT_EQ(h.source, "serial:" + link);
}

TEST(Sensord, ReplaysARawRecordingAsFastAsPossible) {
  const std::string csv = TempDir() + "/rec.csv", log = TempDir() + "/replay.log";
  {
    std::ofstream f(csv);
    f << sensor::kRawCsvHeader << "\n";
    sensor::StaticMotion still(Quat::Identity());
    sensor::MargSimulator sim(still, FakeBoard::Config());
    for (int i = 0; i < 500; ++i) {
      f << sensor::FormatRawCsvLine(sim.Sample(i * 0.01, 100)) << "\n";
      if (i == 100 || i == 200 || i == 300) f << "1,2,not-a-number,4\n";
    }
  }
  const Proc p = Spawn({"--source", "replay", "--replay", csv, "--calibration", "none", "--set", "replay.fast=true",
                        "--lcm-url", "file://" + log + "?mode=w", "--wearer", "rep", "--segment", "l_hand"},
                       "replay");
  EXPECT_EQ(Wait(p, 20), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "MOCAP/rep/l_hand/MARG", "MOCAP/rep/l_hand/HEALTH");
  EXPECT_EQ(l.samples.size(), 500u);
  ASSERT_FALSE(l.health.empty());
  EXPECT_EQ(l.health.back().malformed_input, 3);
  EXPECT_EQ(l.health.back().samples_published, 500);
  // Nominal scale: at rest the z specific force reads about -g.
  EXPECT_NEAR(l.samples[10].accel[2], -9.81, 0.8);
}

// An Xsens MT Manager export of a real MTw, replayed as fast as possible: every valid row one sample,
// factory calibrated (the export's SI values, the normalised magnetometer x xsens.mag_scale); a
// calibration file with source = factory applies its magnetometer fit on top; a six-position
// (counts) calibration is refused for it.
TEST(Sensord, ReplaysAnXsensExportFactoryCalibrated) {
  const std::string file = std::string(MOCAP_TEST_DATA_DIR) + "/xsens/MT_01200454_000-000_00B40DE4.txt";
  const sensor::XsensExport x = sensor::ParseXsensExport(io::ReadFile(file), file);
  ASSERT_GE(x.samples.size(), 3u);
  const std::string log = TempDir() + "/xsens.log";
  const Proc p = Spawn({"--source", "xsens", "--set", "xsens.file=" + file, "--set", "replay.fast=true", "--lcm-url",
                        "file://" + log + "?mode=w", "--wearer", "xs", "--segment", "r_thigh"},
                       "xsens");
  ASSERT_EQ(Wait(p, 20), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "MOCAP/xs/r_thigh/MARG", "MOCAP/xs/r_thigh/HEALTH");
  ASSERT_EQ(l.samples.size(), x.samples.size());
  for (size_t i = 0; i < x.samples.size(); ++i) {
    EXPECT_DOUBLE_EQ(l.samples[i].gyro[0], x.samples[i].gyro.x);
    EXPECT_DOUBLE_EQ(l.samples[i].accel[2], x.samples[i].accel.z);
    EXPECT_NEAR(l.samples[i].mag[1], 50 * x.samples[i].mag.y, 1e-9);
    EXPECT_EQ(l.samples[i].flags & mocap::marg_sample_t::FLAG_UNCALIBRATED, 0);
  }
  // A factory calibration file with a hard-iron offset.
  const std::string cal = TempDir() + "/xs.cal";
  std::ofstream(cal) << "format = mocap-calibration-1\nsensor_id = xs-r_thigh\nsource = factory\nmag.offset = 10 0 0\n";
  const std::string log2 = TempDir() + "/xsens2.log";
  const Proc q = Spawn({"--source", "xsens", "--set", "xsens.file=" + file, "--set", "replay.fast=true", "--calibration",
                        cal, "--lcm-url", "file://" + log2 + "?mode=w", "--wearer", "xs", "--segment", "r_thigh"},
                       "xsens2");
  ASSERT_EQ(Wait(q, 20), 0) << Slurp(q.err_path);
  const Log l2 = ReadLog(log2, "MOCAP/xs/r_thigh/MARG", "MOCAP/xs/r_thigh/HEALTH");
  ASSERT_EQ(l2.samples.size(), x.samples.size());
  EXPECT_NEAR(l2.samples[0].mag[0], 50 * x.samples[0].mag.x - 10, 1e-9);
  // Counts calibration for a factory-calibrated source: a configuration error naming it.
  const std::string six = TempDir() + "/six.cal";
  std::ofstream(six) << sensor::FormatCalibration(sensor::Calibration::Nominal(sensor::CountScale{}, "xs-r_thigh"));
  const Proc r = Spawn({"--source", "xsens", "--set", "xsens.file=" + file, "--calibration", six, "--wearer", "xs",
                        "--segment", "r_thigh", "--lcm-url", "file://" + TempDir() + "/x3.log?mode=w"},
                       "xsens3");
  EXPECT_EQ(Wait(r, 20), 2);
  EXPECT_NE(Slurp(r.err_path).find("use one with source = factory"), std::string::npos) << Slurp(r.err_path);
}

// A device folder of the real x-IMU3 recording replayed as fast as possible: every inertial sample
// one MARG sample in SI units, the 20 Hz magnetometer interpolated (x xio.mag_scale).
TEST(Sensord, ReplaysAnXimu3RecordingFolder) {
  const std::string dir = std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body/pelvis 64F0EDBF (UDP)";
  const sensor::XioRecording x = sensor::ParseXioRecording(io::ReadFile(dir + "/Inertial.csv.gz"),
                                                           io::ReadFile(dir + "/Magnetometer.csv.gz"), "", dir);
  const std::string log = TempDir() + "/xio.log";
  const Proc p = Spawn({"--source", "xio", "--set", "xio.folder=" + dir, "--set", "replay.fast=true", "--lcm-url",
                        "file://" + log + "?mode=w", "--wearer", "xio", "--segment", "pelvis"},
                       "xio");
  ASSERT_EQ(Wait(p, 20), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "MOCAP/xio/pelvis/MARG", "MOCAP/xio/pelvis/HEALTH");
  ASSERT_EQ(l.samples.size(), 900u);
  ASSERT_EQ(x.samples.size(), 900u);
  for (size_t i = 0; i < 900; i += 37) {
    EXPECT_DOUBLE_EQ(l.samples[i].gyro[2], x.samples[i].gyro.z);
    EXPECT_DOUBLE_EQ(l.samples[i].accel[0], x.samples[i].accel.x);
    if (std::isfinite(x.samples[i].mag.x)) {
      EXPECT_NEAR(l.samples[i].mag[0], 50 * x.samples[i].mag.x, 1e-9);
    }
  }
  EXPECT_NEAR(std::sqrt(l.samples[5].accel[0] * l.samples[5].accel[0] + l.samples[5].accel[1] * l.samples[5].accel[1] +
                        l.samples[5].accel[2] * l.samples[5].accel[2]),
              9.81, 0.1);
}

// Played from a given start and device origin: samples before the origin skipped, each sample's
// time the start plus its device time after the origin (when it was due, not when it was sent).
TEST(Sensord, PlaysARecordingFromAStartAndADeviceOrigin) {
  const std::string dir = std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body/pelvis 64F0EDBF (UDP)";
  const sensor::XioRecording x = sensor::ParseXioRecording(io::ReadFile(dir + "/Inertial.csv.gz"), "", "", dir);
  // Origin 2 s into the recording, start 1 s from now; 1.5 s played.
  const int64_t origin_us = x.samples.front().t_us + 2000000;
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  const int64_t start = (static_cast<int64_t>(now.tv_sec) + 1) * 1000000;
  const std::string log = TempDir() + "/xio_start.log";
  char sbuf[64], obuf[64];
  std::snprintf(sbuf, sizeof sbuf, "replay.start=%.6f", 1e-6 * static_cast<double>(start));
  std::snprintf(obuf, sizeof obuf, "replay.device_origin=%.6f", 1e-6 * static_cast<double>(origin_us));
  const Proc p = Spawn({"--source", "xio", "--set", "xio.folder=" + dir, "--set", sbuf, "--set", obuf, "--duration", "3.5",
                        "--lcm-url", "file://" + log + "?mode=w", "--wearer", "xio", "--segment", "pelvis"},
                       "xio_start");
  ASSERT_EQ(Wait(p, 20), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "MOCAP/xio/pelvis/MARG", "MOCAP/xio/pelvis/HEALTH");
  ASSERT_GT(l.samples.size(), 50u);
  size_t k = 0;
  while (x.samples[k].t_us < origin_us) ++k;  // the first sample played
  for (size_t i = 0; i < l.samples.size(); ++i) {
    EXPECT_EQ(l.samples[i].utime, start + (x.samples[k + i].t_us - origin_us)) << i;
    EXPECT_DOUBLE_EQ(l.samples[i].gyro[0], x.samples[k + i].gyro.x) << i;
  }
}

TEST(Sensord, ReplayStartAndOriginErrorsNameTheKey) {
  for (const auto& [set, key] : std::vector<std::pair<std::string, std::string>>{
           {"replay.start=site", "MOCAP_SITE_START"}, {"replay.device_origin=-3", "replay.device_origin"},
           {"replay.start=-1", "replay.start"}}) {
    const Proc p = Spawn({"--source", "xio", "--set", "xio.folder=/x", "--set", set, "--dump-config"}, "replay_err");
    EXPECT_EQ(Wait(p, 10), 2) << set;
    EXPECT_NE(Slurp(p.err_path).find(key), std::string::npos) << set << ": " << Slurp(p.err_path);
  }
}

// The real recording's left foot as a live x-IMU3 sends it: binary inertial messages and ASCII
// magnetometer messages (its own 20 Hz timestamps) with garbage between, over a pty (USB serial)
// and over UDP: every inertial message one published sample, in SI units, the magnetometer
// resampled, host times increasing.
std::string Ximu3Stream(size_t* inertial, std::vector<sensor::XioSample>* samples) {
  const std::string dir = std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body/Left Foot 64F0EBCE (UDP)";
  const std::string ins = io::ReadFile(dir + "/Inertial.csv.gz"), mag = io::ReadFile(dir + "/Magnetometer.csv.gz");
  const sensor::XioRecording r = sensor::ParseXioRecording(ins, "", "", dir);
  *samples = r.samples;
  // The magnetometer rows themselves (time, a.u.).
  std::vector<std::pair<int64_t, Vec3>> mags;
  {
    std::istringstream in(mag);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      double v[4];
      std::string err;
      if (mocap::csv::ParseNumbers(line, 4, v, &err)) mags.push_back({static_cast<int64_t>(v[0]), {v[1], v[2], v[3]}});
    }
  }
  std::string out;
  size_t k = 0;
  for (size_t i = 0; i < r.samples.size(); ++i) {
    while (k < mags.size() && mags[k].first <= r.samples[i].t_us) {
      sensor::Ximu3Message m{};
      m.kind = sensor::Ximu3Message::kMagnetometer;
      m.t_us = mags[k].first;
      m.a = mags[k].second;
      out += sensor::EncodeXimu3Ascii(m);
      ++k;
    }
    sensor::Ximu3Message m{};
    m.kind = sensor::Ximu3Message::kInertial;
    m.t_us = r.samples[i].t_us;
    m.a = r.samples[i].gyro * (180 / M_PI);
    m.b = r.samples[i].accel / 9.80665;
    out += sensor::EncodeXimu3Binary(m);
    if (i % 200 == 7) out += "noise on the line\n";
  }
  *inertial = r.samples.size();
  return out;
}

void CheckXimu3Log(const Log& l, size_t inertial, const std::vector<sensor::XioSample>& truth) {
  ASSERT_EQ(l.samples.size(), inertial);
  size_t with_mag = 0;
  for (size_t i = 0; i < inertial; ++i) {
    EXPECT_NEAR(l.samples[i].gyro[1], truth[i].gyro.y, 1e-4 * std::max(1.0, std::fabs(truth[i].gyro.y)));
    EXPECT_NEAR(l.samples[i].accel[2], truth[i].accel.z, 1e-4);
    if (i > 0) {
      EXPECT_GT(l.samples[i].utime, l.samples[i - 1].utime) << i;
    }
    with_mag += std::isfinite(l.samples[i].mag[0]);
  }
  EXPECT_GE(with_mag, inertial - 3);
  ASSERT_FALSE(l.health.empty());
  EXPECT_EQ(l.health.back().malformed_input, 0);  // the noise lines are other messages, not malformed
}

TEST(Sensord, ReadsALiveXimu3OverSerialAndUdp) {
  size_t inertial = 0;
  std::vector<sensor::XioSample> truth;
  const std::string bytes = Ximu3Stream(&inertial, &truth);
  {  // USB serial: a pty
    int master = -1, slave = -1;
    char name[128];
    ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
    termios t{};
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    const std::string link = TempDir() + "/ximu3_tty";
    unlink(link.c_str());
    ASSERT_EQ(symlink(name, link.c_str()), 0);
    const std::string log = TempDir() + "/ximu3_serial.log";
    const Proc p = Spawn({"--source", "ximu3", "--set", "serial.device=" + link, "--duration", "4", "--lcm-url",
                          "file://" + log + "?mode=w", "--wearer", "xi", "--segment", "l_foot"},
                         "ximu3_serial");
    ASSERT_TRUE(test::WaitUntilOpen(p.pid, link, 15)) << Slurp(p.err_path);
    for (size_t at = 0; at < bytes.size();) {
      const ssize_t n = write(master, bytes.data() + at, std::min<size_t>(4096, bytes.size() - at));
      ASSERT_GT(n, 0);
      at += static_cast<size_t>(n);
    }
    EXPECT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);
    close(master);
    close(slave);
    CheckXimu3Log(ReadLog(log, "MOCAP/xi/l_foot/MARG", "MOCAP/xi/l_foot/HEALTH"), inertial, truth);
  }
  {  // UDP: datagrams of a few messages each, to the port the daemon listens on
    const int port = 20000 + static_cast<int>(getpid() % 20000);
    const std::string log = TempDir() + "/ximu3_udp.log";
    const Proc p = Spawn({"--source", "ximu3", "--set", "ximu3.transport=udp", "--set",
                          "ximu3.udp_port=" + std::to_string(port), "--duration", "4", "--lcm-url",
                          "file://" + log + "?mode=w", "--wearer", "xi", "--segment", "l_foot"},
                         "ximu3_udp");
    // Wait until a socket is bound to the port (/proc/net/udp lists it), then send.
    char hex[8];
    std::snprintf(hex, sizeof hex, ":%04X ", port);
    bool bound = false;
    for (int i = 0; i < 1500 && !bound; ++i) {
      bound = Slurp("/proc/net/udp").find(hex) != std::string::npos;
      if (!bound) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_TRUE(bound) << Slurp(p.err_path);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const int s = socket(AF_INET, SOCK_DGRAM, 0);
    size_t at = 0;
    while (at < bytes.size()) {  // a datagram ends after a line feed, ~300 bytes each
      size_t end = bytes.find('\n', std::min(bytes.size() - 1, at + 300));
      end = end == std::string::npos ? bytes.size() : end + 1;
      ASSERT_EQ(sendto(s, bytes.data() + at, end - at, 0, reinterpret_cast<sockaddr*>(&a), sizeof a),
                static_cast<ssize_t>(end - at));
      at = end;
      if (at % 8 == 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    close(s);
    EXPECT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);
    CheckXimu3Log(ReadLog(log, "MOCAP/xi/l_foot/MARG", "MOCAP/xi/l_foot/HEALTH"), inertial, truth);
  }
  {  // TCP: the device is the server; it closes after the recording (the daemon then retries)
    const int srv = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(bind(srv, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ASSERT_EQ(listen(srv, 1), 0);
    socklen_t len = sizeof a;
    getsockname(srv, reinterpret_cast<sockaddr*>(&a), &len);
    const std::string log = TempDir() + "/ximu3_tcp.log";
    const Proc p = Spawn({"--source", "ximu3", "--set", "ximu3.transport=tcp", "--set",
                          "ximu3.tcp=127.0.0.1:" + std::to_string(ntohs(a.sin_port)), "--duration", "4", "--lcm-url",
                          "file://" + log + "?mode=w", "--wearer", "xi", "--segment", "l_foot"},
                         "ximu3_tcp");
    const int c = accept(srv, nullptr, nullptr);
    ASSERT_GE(c, 0);
    for (size_t at = 0; at < bytes.size();) {
      const ssize_t n = write(c, bytes.data() + at, std::min<size_t>(1000, bytes.size() - at));
      ASSERT_GT(n, 0);
      at += static_cast<size_t>(n);
    }
    close(c);
    close(srv);
    EXPECT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);
    CheckXimu3Log(ReadLog(log, "MOCAP/xi/l_foot/MARG", "MOCAP/xi/l_foot/HEALTH"), inertial, truth);
  }
}

// A Linux IIO IMU: the sysfs tree a driver exposes (an accelerometer + gyro device with a
// timestamp, a separate magnetometer device), built in a temporary folder, its character devices
// FIFOs fed with scans in the driver's byte layout. The daemon enables the scan elements and the
// buffers, reads scan by scan, and publishes the counts at the driver's scales.
void WriteFile(const std::string& path, const std::string& text) { std::ofstream(path) << text << "\n"; }

TEST(Sensord, ReadsALinuxIioImuFromItsSysfsTreeAndCharacterDevices) {
  const std::string root = TempDir() + "/iio_root";
  const std::string sys = root + "/sys/bus/iio/devices";
  std::string out;
  ASSERT_EQ(std::system(("rm -rf '" + root + "' && mkdir -p '" + sys + "/iio:device0/scan_elements' '" + sys +
                         "/iio:device0/buffer' '" + sys + "/iio:device1/scan_elements' '" + sys + "/iio:device1/buffer' '" +
                         root + "/dev'").c_str()),
            0);
  // device0: in_accel_x,y,z (le:s16), in_anglvel_x,y,z (be:s16: the chip's order), timestamp (le:s64).
  const std::string d0 = sys + "/iio:device0", d1 = sys + "/iio:device1";
  WriteFile(d0 + "/name", "mpu9250");
  WriteFile(d0 + "/in_accel_scale", "0.000598");
  WriteFile(d0 + "/in_anglvel_scale", "0.000133090");
  WriteFile(d0 + "/sampling_frequency", "50");
  const char* axes[] = {"x", "y", "z"};
  int index = 0;
  for (const char* kind : {"accel", "anglvel"})
    for (const char* a : axes) {
      const std::string n = d0 + "/scan_elements/in_" + kind + "_" + a;
      WriteFile(n + "_en", "0");
      WriteFile(n + "_index", std::to_string(index++));
      WriteFile(n + "_type", std::string(kind) == "accel" ? "le:s16/16>>0" : "be:s16/16>>0");
    }
  WriteFile(d0 + "/scan_elements/in_temp_en", "0");  // not ours: stays disabled
  WriteFile(d0 + "/scan_elements/in_temp_index", "6");
  WriteFile(d0 + "/scan_elements/in_temp_type", "le:s16/16>>0");
  for (const std::string& d : {d0, d1}) {
    WriteFile(d + "/scan_elements/in_timestamp_en", "0");
    WriteFile(d + "/scan_elements/in_timestamp_index", d == d0 ? "7" : "3");
    WriteFile(d + "/scan_elements/in_timestamp_type", "le:s64/64>>0");
    WriteFile(d + "/buffer/enable", "0");
    WriteFile(d + "/buffer/length", "2");
  }
  WriteFile(d1 + "/name", "ak8963");
  WriteFile(d1 + "/in_magn_scale", "0.0015");  // Gauss per count
  for (int i = 0; i < 3; ++i) {
    const std::string n = d1 + "/scan_elements/in_magn_" + axes[i];
    WriteFile(n + "_en", "0");
    WriteFile(n + "_index", std::to_string(i));
    WriteFile(n + "_type", "le:s16/16>>0");
  }
  for (const char* dev : {"iio:device0", "iio:device1"}) ASSERT_EQ(mkfifo((root + "/dev/" + dev).c_str(), 0600), 0);
  const std::string log = TempDir() + "/iio.log";
  const Proc p = Spawn({"--source", "iio", "--set", "iio.root=" + root, "--set", "iio.magn_device=iio:device1",
                        "--set", "iio.sampling_frequency=100", "--calibration", "none", "--duration", "3", "--lcm-url",
                        "file://" + log + "?mode=w", "--wearer", "pi", "--segment", "chest"},
                       "iio");
  ASSERT_TRUE(test::WaitUntilOpen(p.pid, root + "/dev/iio:device0", 15)) << Slurp(p.err_path);
  ASSERT_TRUE(test::WaitUntilOpen(p.pid, root + "/dev/iio:device1", 15)) << Slurp(p.err_path);
  EXPECT_EQ(test::Slurp(d0 + "/buffer/enable"), "1");
  EXPECT_EQ(test::Slurp(d0 + "/scan_elements/in_anglvel_z_en"), "1");
  EXPECT_EQ(test::Slurp(d0 + "/scan_elements/in_temp_en"), "0\n");
  EXPECT_EQ(test::Slurp(d0 + "/sampling_frequency"), "100");
  // The scans: device0 = 6 x s16 (12 bytes), timestamp at 16 (aligned to 8): 24 bytes.
  auto put16 = [](std::string* b, size_t at, int16_t v, bool be) {
    const uint16_t u = static_cast<uint16_t>(v);
    (*b)[at] = static_cast<char>(be ? u >> 8 : u & 0xFF);
    (*b)[at + 1] = static_cast<char>(be ? u & 0xFF : u >> 8);
  };
  const int n = 250;  // 2.5 s at 100 Hz, a field every 5th scan for the first 2 s
  std::string mag_bytes, imu_bytes;
  const int64_t t0 = 1797000000000000000;  // ns
  for (int i = 0; i < n; ++i) {
    std::string s(24, '\0');
    for (int a = 0; a < 3; ++a) {
      put16(&s, 2 * a, static_cast<int16_t>(1000 * (a + 1) + i), false);
      put16(&s, 6 + 2 * a, static_cast<int16_t>(-100 * (a + 1) - i), true);
    }
    const int64_t t = t0 + static_cast<int64_t>(i) * 10000000;
    std::memcpy(&s[16], &t, 8);
    imu_bytes += s;
    if (i % 5 == 0 && i < 200) {  // the magnetometer at 20 Hz: 3 x s16, timestamp at 8: 16 bytes
      std::string m(16, '\0');
      for (int a = 0; a < 3; ++a) put16(&m, 2 * a, static_cast<int16_t>(200 + 10 * a), false);
      std::memcpy(&m[8], &t, 8);
      mag_bytes += m;
    }
  }
  const int fm = open((root + "/dev/iio:device1").c_str(), O_WRONLY);
  const int fi = open((root + "/dev/iio:device0").c_str(), O_WRONLY);
  ASSERT_GE(fm, 0);
  ASSERT_GE(fi, 0);
  // 10 inertial scans a write, each chunk's fields (2 scans of 16 bytes) just before it; then a
  // last 0.5 s of inertial scans without a field: a held field older than 250 ms is not used.
  for (size_t k = 0; k * 240 < imu_bytes.size(); ++k) {
    if (32 * k < mag_bytes.size()) {
      ASSERT_EQ(write(fm, mag_bytes.data() + 32 * k, 32), 32);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_EQ(write(fi, imu_bytes.data() + 240 * k, 240), 240);
  }
  close(fi);
  close(fm);
  EXPECT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "MOCAP/pi/chest/MARG", "MOCAP/pi/chest/HEALTH");
  ASSERT_EQ(l.samples.size(), static_cast<size_t>(n));
  for (int i = 0; i < n; i += 17) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(l.samples[i].accel[a], (1000 * (a + 1) + i) * 0.000598, 1e-9) << i;
      EXPECT_NEAR(l.samples[i].gyro[a], (-100 * (a + 1) - i) * 0.000133090, 1e-9) << i;
      if (i < 200) {
        EXPECT_NEAR(l.samples[i].mag[a], (200 + 10 * a) * 0.0015 * 100, 1e-9) << i;  // Gauss -> uT
      } else if (i > 222) {  // the last field (i = 195) is more than 250 ms old: none
        EXPECT_TRUE(std::isnan(l.samples[i].mag[a])) << i;
      }
    }
    if (i > 0) {
      EXPECT_GT(l.samples[i].utime, l.samples[i - 1].utime);
    }
  }
}

TEST(Sensord, CalibratedSimulatedSamplesAreInSiUnits) {
  const std::string log = TempDir() + "/sim.log";
  const Proc p = Spawn({"--set", "sim.motion=static", "--duration", "1.5", "--lcm-url", "file://" + log + "?mode=w",
                        "--wearer", "sim", "--rate", "200"},
                       "sim");
  EXPECT_EQ(Wait(p, 10), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "MOCAP/sim/pelvis/MARG", "MOCAP/sim/pelvis/HEALTH");
  ASSERT_GT(l.samples.size(), 250u);
  double g = 0, b = 0;
  for (const auto& s : l.samples) {
    g += std::sqrt(s.accel[0] * s.accel[0] + s.accel[1] * s.accel[1] + s.accel[2] * s.accel[2]);
    b += std::sqrt(s.mag[0] * s.mag[0] + s.mag[1] * s.mag[1] + s.mag[2] * s.mag[2]);
    EXPECT_TRUE(s.flags & marg_sample_t::FLAG_SIMULATED);
    EXPECT_FALSE(s.flags & marg_sample_t::FLAG_UNCALIBRATED);
  }
  EXPECT_NEAR(g / l.samples.size(), 9.80665, 0.01);  // sim-truth calibration: errors removed
  EXPECT_NEAR(b / l.samples.size(), 50.0, 0.1);
}

TEST(Sensord, PolarityFlipIsDetectedCountedAndResetAutomatically) {
  // A 3500 uT upset at 1.0-1.3 s flips the simulated magnetometer. The daemon flags the flipped
  // samples, counts one flip in health, sends the set/reset pulse, and the flag clears.
  const std::string log = TempDir() + "/flip.log";
  const Proc p = Spawn({"--set", "sim.motion=static", "--set", "sim.disturbance=1.0 1.3 3500 0 0", "--duration", "5",
                        "--lcm-url", "file://" + log + "?mode=w", "--wearer", "flip", "--rate", "100"},
                       "flip");
  EXPECT_EQ(Wait(p, 15), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "MOCAP/flip/pelvis/MARG", "MOCAP/flip/pelvis/HEALTH");
  ASSERT_GT(l.samples.size(), 450u);
  int flagged = 0;
  for (const auto& s : l.samples) flagged += (s.flags & marg_sample_t::FLAG_MAG_FLIPPED) != 0;
  EXPECT_GT(flagged, 0);
  EXPECT_FALSE(l.samples[100].flags & marg_sample_t::FLAG_MAG_FLIPPED);  // before the upset
  EXPECT_FALSE(l.samples.back().flags & marg_sample_t::FLAG_MAG_FLIPPED);  // after set/reset
  EXPECT_EQ(l.health.back().mag_flips, 1);
  EXPECT_NE(Slurp(p.err_path).find("set/reset pulse sent"), std::string::npos);
}

TEST(Sensord, ConfigurationErrorsNameTheKeyAndExitTwo) {
  auto run = [](const std::vector<std::string>& args) {
    const Proc p = Spawn(args, "cfg");
    const int rc = Wait(p, 10);
    return std::make_pair(rc, Slurp(p.err_path));
  };
  const std::string bad_cal = TempDir() + "/bad.cal";
  std::ofstream(bad_cal) << "format = mocap-calibration-1\ngyro.lsb = 0.001\naccel.lsb = x\n";
  const std::string conf = TempDir() + "/d.conf";
  std::ofstream(conf) << "wearer = alice\nrate_hz = 5000\n";
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  } cases[] = {
      {{"--source", "serial"}, "calibration: required"},
      {{"--source", "serial", "--calibration", TempDir() + "/missing.cal"}, "missing.cal"},
      {{"--source", "serial", "--calibration", bad_cal}, "accel.lsb"},
      {{"--segment", "tail"}, "segment"},
      {{"--set", "sim.motion=dance"}, "sim.motion"},
      {{"-c", conf}, "rate_hz"},
      {{"--set", "bogus=1"}, "bogus: unknown key"},
      {{"--source", "replay"}, "replay.file"},
  };
  for (const auto& c : cases) {
    const auto [rc, err] = run(c.args);
    EXPECT_EQ(rc, 2) << err;
    EXPECT_NE(err.find(c.expect), std::string::npos) << err;
  }
  // --dump-config shows the layered result: file, then flags.
  const Proc p = Spawn({"-c", conf, "--rate", "250", "--dump-config"}, "dump");
  EXPECT_EQ(Wait(p, 10), 0);
  const std::string dump = Slurp(p.err_path);
  EXPECT_NE(dump.find("wearer = alice"), std::string::npos) << dump;
  EXPECT_NE(dump.find("rate_hz = 250"), std::string::npos) << dump;
}

}  // namespace
