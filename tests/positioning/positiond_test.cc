// mocap-positiond as a real process: NMEA from a file and through a pty (garbage, a pulled device),
// a UWB tag through a pty, the simulated receiver, and a real gpsd (started here on a private port,
// fed by mocap-nmea-replay over TCP, restarted mid-run). The daemon publishes into an LCM log
// (file:// provider), which the test reads back.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <pty.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mocap/io/line_reader.h"
#include "mocap/node_status_t.hpp"
#include "mocap/positioning/fix_simulator.h"
#include "mocap/positioning/nmea.h"
#include "mocap/positioning/site_frame.h"
#include "mocap/positioning/uwb.h"
#include "mocap/root_fix_t.hpp"
#include "support/process.h"

namespace {

using namespace mocap;
using namespace std::chrono_literals;

std::string TempDir() {
  static std::string dir = [] {
    char tmpl[] = "/tmp/mocap_positiond_test_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return dir;
}
std::string Data(const std::string& f) { return std::string(MOCAP_TEST_DATA_DIR) + "/" + f; }

using test::Proc;
using test::Slurp;
using test::Wait;

Proc Spawn(const std::string& bin, const std::vector<std::string>& args, const std::string& name) {
  return test::Spawn(bin, args, TempDir() + "/" + name + ".stderr");
}

void Stop(const Proc& p) {
  kill(p.pid, SIGTERM);
  Wait(p, 5);
}

struct Log {
  std::vector<root_fix_t> fixes;
  std::vector<node_status_t> status;
  int64_t Counter(const std::string& name) const {
    if (status.empty()) return -1;
    const node_status_t& s = status.back();
    for (int i = 0; i < s.num_counters; ++i)
      if (s.counter_names[i] == name) return s.counter_values[i];
    return 0;
  }
  std::vector<root_fix_t> Good() const {
    std::vector<root_fix_t> g;
    for (const auto& f : fixes)
      if (f.fix_type != root_fix_t::FIX_NONE) g.push_back(f);
    return g;
  }
};

Log ReadLog(const std::string& path, const std::string& wearer) {
  Log out;
  lcm::LogFile log(path, "r");
  EXPECT_TRUE(log.good()) << path;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == "MOCAP/" + wearer + "/FIX") {
      root_fix_t m;
      EXPECT_GE(m.decode(ev->data, 0, ev->datalen), 0);
      out.fixes.push_back(m);
    } else if (ev->channel == "MOCAP/NODE/positiond-" + wearer) {
      node_status_t m;
      EXPECT_GE(m.decode(ev->data, 0, ev->datalen), 0);
      out.status.push_back(m);
    }
  }
  return out;
}

std::vector<std::string> Args(const std::string& log, const std::string& wearer, std::vector<std::string> more) {
  std::vector<std::string> a = {"--lcm-url", "file://" + log + "?mode=w", "--wearer", wearer};
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

// A pty whose slave is reachable through `link` (the "serial device").
class FakeDevice {
 public:
  void Plug(const std::string& link) {
    int slave = -1;
    char name[128];
    ASSERT_EQ(openpty(&master_, &slave, name, nullptr, nullptr), 0);
    fcntl(master_, F_SETFD, FD_CLOEXEC);
    termios t{};
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    close(slave);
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
  }
  void Write(const std::string& bytes) {
    size_t off = 0;
    while (off < bytes.size()) {
      const ssize_t n = write(master_, bytes.data() + off, bytes.size() - off);
      ASSERT_GT(n, 0);
      off += static_cast<size_t>(n);
    }
  }
  ~FakeDevice() {
    if (master_ >= 0) close(master_);
  }

 private:
  int master_ = -1;
  std::string link_;
};

std::vector<std::string> NmeaLines(const std::string& file) {
  io::LineReader r(Data("nmea/" + file));
  std::vector<std::string> v;
  std::string l;
  while (r.Next(&l))
    if (!l.empty() && l[0] != '#') v.push_back(l);
  return v;
}

int FreePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  close(s);
  return ntohs(a.sin_port);
}

// The skytraq log: stationary DGPS with GST. Every GGA gives one fix, in the order of the file, in
// the site frame whose origin is the first fix.
TEST(Positiond, NmeaFileDgpsWithGst) {
  positioning::NmeaParser parser;
  std::vector<positioning::GnssFix> expect;
  for (const auto& l : NmeaLines("skytraq-dgps.log")) {
    positioning::GnssFix f;
    bool have = false;
    parser.Feed(l, &f, &have);
    if (have) expect.push_back(f);
  }
  ASSERT_GT(expect.size(), 50u);
  const std::string log = TempDir() + "/nmea_file.log";
  const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "sky", {"--source", "nmea", "--device", Data("nmea/skytraq-dgps.log"),
                                                  "--set", "nmea.pace=fast", "--set", "antenna.lever_arm=0 0.05 -0.12"}), "nmea_file");
  ASSERT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "sky");
  ASSERT_EQ(l.fixes.size(), expect.size());
  positioning::SiteFrame site({expect[0].latitude_deg, expect[0].longitude_deg, expect[0].height_m});
  for (size_t i = 0; i < expect.size(); ++i) {
    const root_fix_t& f = l.fixes[i];
    EXPECT_EQ(f.fix_type, root_fix_t::FIX_DGPS);
    EXPECT_EQ(f.source, "nmea");
    EXPECT_DOUBLE_EQ(f.latitude_deg, expect[i].latitude_deg);
    EXPECT_DOUBLE_EQ(f.longitude_deg, expect[i].longitude_deg);
    const Vec3 w = site.Forward({expect[i].latitude_deg, expect[i].longitude_deg, expect[i].height_m});
    EXPECT_NEAR(f.p_local[0], w.x, 1e-9);
    EXPECT_NEAR(f.p_local[1], w.y, 1e-9);
    EXPECT_NEAR(f.p_local[2], w.z, 1e-9);
    EXPECT_NEAR(f.sigma_local[0], expect[i].sigma_n, 1e-9);
    EXPECT_NEAR(f.sigma_local[2], expect[i].sigma_d, 1e-9);
    EXPECT_EQ(f.antenna_segment, 2);  // head
    EXPECT_DOUBLE_EQ(f.lever_arm[1], 0.05);
    EXPECT_DOUBLE_EQ(f.lever_arm[2], -0.12);
    EXPECT_EQ(f.num_satellites, expect[i].satellites);
    EXPECT_EQ(f.utime, f.receive_utime);  // a recording: stamped on receipt, not with 2016's time
  }
  EXPECT_EQ(l.fixes[0].p_local[0], 0.0);
  // Stationary: the scatter of the DGPS fixes is a few metres at most.
  for (const auto& f : l.fixes) EXPECT_LT(std::hypot(f.p_local[0], f.p_local[1]), 5.0);
  ASSERT_FALSE(l.status.empty());
  EXPECT_EQ(l.Counter("nmea_used"), parser.counters().used);
  EXPECT_EQ(l.Counter("fixes_published"), static_cast<int64_t>(expect.size()));
}

// A recording whose time jumps 00:00:01 -> 23:59:59 (and back) paced in real time: the jump restarts
// the pacing instead of a day's sleep; --duration and SIGTERM end the daemon while it paces.
TEST(Positiond, NmeaFileWithATimeJumpIsPacedAndStops) {
  auto gga = [](const std::string& hhmmss) {
    const std::string body = "GPGGA," + hhmmss + ".00,5200.0000,N,00422.0000,E,1,08,1.0,10.0,M,47.0,M,,";
    unsigned char c = 0;
    for (char ch : body) c ^= static_cast<unsigned char>(ch);
    char cs[8];
    std::snprintf(cs, sizeof cs, "*%02X", c);
    return "$" + body + cs + "\r\n";
  };
  const std::string file = TempDir() + "/jump.nmea";
  {
    std::ofstream f(file);
    f << gga("000000") << gga("000001") << gga("235959") << gga("235959") << gga("000002") << gga("000003");
    for (int s = 4; s < 50; ++s) f << gga("0000" + std::string(s < 10 ? "0" : "") + std::to_string(s));
  }
  {
    const std::string log = TempDir() + "/jump_a.log";
    const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "jmp", {"--source", "nmea", "--device", file, "--duration", "4"}), "jump_a");
    ASSERT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);  // was: asleep until 23:59:59 came round
    EXPECT_NE(Slurp(p.err_path).find("time jumps"), std::string::npos) << Slurp(p.err_path);
    EXPECT_GE(ReadLog(log, "jmp").fixes.size(), 4u);
  }
  {
    const std::string log = TempDir() + "/jump_b.log";
    const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "jmp", {"--source", "nmea", "--device", file}), "jump_b");
    std::this_thread::sleep_for(1500ms);
    kill(p.pid, SIGTERM);
    ASSERT_EQ(Wait(p, 30), 0) << Slurp(p.err_path);
  }
}

// A receiver on a serial port: the Haicom walk (no fix first, then autonomous fixes) through a pty,
// with garbage and broken sentences, then the cable pulled for 1.5 s and plugged back in.
TEST(Positiond, NmeaSerialThroughAPtyWithGarbageAndAPulledCable) {
  const std::string link = TempDir() + "/ttyGPS", log = TempDir() + "/nmea_pty.log";
  FakeDevice dev;
  dev.Plug(link);
  const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "pty", {"--source", "nmea", "--device", link, "--duration", "6",
                                                  "--origin", "-27.21 153.05 40", "--set", "lost_timeout=0.5",
                                                  "--set", "health_period=0.25", "--set", "serial.reopen_max=0.2"}), "nmea_pty");
  ASSERT_TRUE(test::WaitUntilOpen(p.pid, link, 15)) << "the daemon never opened " << link;
  const auto lines = NmeaLines("haicom-305N.log");
  const size_t half = lines.size() / 2;
  std::string first;
  for (size_t i = 0; i < half; ++i) first += lines[i] + "\r\n";
  first += "\x01\x02\xff garbage\r\n$GPGGA,095300.000,2712.6404,S,15303.1201,E,1,05,1.5,4.0,M,42.2,M,,0000*00\r\n";  // bad checksum
  first += "$GPGGA,095300.000,2712.64*\r\n";  // truncated
  dev.Write(first);
  std::this_thread::sleep_for(500ms);
  dev.Pull();
  std::this_thread::sleep_for(1500ms);
  dev.Plug(link);
  ASSERT_TRUE(test::WaitUntilOpen(p.pid, link, 15)) << "the daemon never reopened " << link;
  std::string second;
  for (size_t i = half; i < lines.size(); ++i) second += lines[i] + "\r\n";
  dev.Write(second);
  ASSERT_EQ(Wait(p, 15), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "pty");
  positioning::NmeaParser parser;
  int expect_good = 0, expect_none = 0;
  for (const auto& s : lines) {
    positioning::GnssFix f;
    bool have = false;
    parser.Feed(s, &f, &have);
    if (have) (f.type == positioning::FixType::kNone ? expect_none : expect_good)++;
  }
  EXPECT_EQ(static_cast<int>(l.Good().size()), expect_good);
  EXPECT_GE(static_cast<int>(l.fixes.size()) - expect_good, expect_none + 1);  // + the lost reports while unplugged
  EXPECT_GE(l.Counter("nmea_bad_checksum"), 1);
  EXPECT_GE(l.Counter("nmea_malformed") + l.Counter("nmea_no_checksum"), 1);
  EXPECT_GE(l.Counter("reopens"), 1);
  EXPECT_GE(l.Counter("lost_events"), 1);
  bool saw_reopening = false;
  for (const auto& s : l.status) saw_reopening |= s.state == 3;
  EXPECT_TRUE(saw_reopening);
  // The walk (5 m west, 10 m south, back) in the configured site frame, a few hundred metres at most.
  for (const auto& f : l.Good()) {
    EXPECT_TRUE(std::isfinite(f.p_local[0]));
    EXPECT_LT(std::hypot(f.p_local[0], f.p_local[1]), 2000.0);
    EXPECT_TRUE(std::isfinite(f.sigma_local[0]));  // from HDOP: the Haicom sends no GST
    EXPECT_GT(f.sigma_local[0], 0);
  }
  // Fixes arrive again after the replug: the second half of the walk has good fixes, all counted above.
  int second_good = 0;
  for (size_t i = half; i < lines.size(); ++i) {
    positioning::GnssFix f;
    bool have = false;
    parser.Feed(lines[i], &f, &have);
    second_good += have && f.type != positioning::FixType::kNone;
  }
  EXPECT_GT(second_good, 10);
}

TEST(Positiond, UwbTagThroughAPty) {
  const std::string link = TempDir() + "/ttyUWB", log = TempDir() + "/uwb.log";
  FakeDevice dev;
  dev.Plug(link);
  const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "tag", {"--source", "uwb", "--device", link, "--duration", "2.5",
                                                  "--origin", "52.0 4.37 0", "--set", "uwb.heading=90",
                                                  "--set", "uwb.origin=10 20 0", "--set", "uwb.min_quality=50",
                                                  "--set", "antenna.segment=pelvis"}), "uwb");
  ASSERT_TRUE(test::WaitUntilOpen(p.pid, link, 15)) << "the daemon never opened " << link;
  std::string s = "dwm> lec\r\n";
  for (int i = 0; i < 20; ++i) {
    char b[200];
    std::snprintf(b, sizeof b, "DIST,3,AN0,1151,5.00,8.00,2.25,6.48,AN1,0CA8,0.00,0.00,2.25,4.54,AN2,111C,5.00,0.00,2.25,3.08,POS,%.2f,2.00,1.00,%d\r\n",
                  0.1 * i, i == 5 ? 20 : 90);
    s += b;
    if (i == 7) s += "POS,1.0,,1.0,90\r\n";      // malformed
    if (i == 9) s += "DIST,1,AN0,1151,5.00,8.00,2.25,6.48\r\n";  // ranges only
  }
  dev.Write(s);
  ASSERT_EQ(Wait(p, 10), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "tag");
  const auto good = l.Good();
  ASSERT_EQ(good.size(), 19u);  // one below min_quality
  positioning::SiteFrame site({52.0, 4.37, 0});
  for (size_t k = 0; k < good.size(); ++k) {
    const int i = k < 5 ? static_cast<int>(k) : static_cast<int>(k) + 1;
    const root_fix_t& f = good[k];
    EXPECT_EQ(f.fix_type, root_fix_t::FIX_UWB);
    EXPECT_NEAR(f.p_local[0], 10 + 2.0, 1e-9);      // north = anchor y
    EXPECT_NEAR(f.p_local[1], 20 + 0.1 * i, 1e-9);  // east = anchor x
    EXPECT_NEAR(f.p_local[2], -1.0, 1e-9);
    EXPECT_EQ(f.num_satellites, 3);
    EXPECT_NEAR(f.sigma_local[0], 0.1 * 100 / 90, 1e-6);
    const positioning::Geodetic g = site.Reverse({f.p_local[0], f.p_local[1], f.p_local[2]});
    EXPECT_NEAR(f.latitude_deg, g.latitude_deg, 1e-12);
    EXPECT_EQ(f.antenna_segment, 0);
  }
  EXPECT_EQ(l.Counter("uwb_malformed"), 1);
  EXPECT_EQ(l.Counter("uwb_low_quality"), 1);
  EXPECT_EQ(l.Counter("uwb_ranges_only"), 1);
}

// The simulated RTK receiver: the published fixes are exactly the simulator's for the seed.
TEST(Positiond, SimulatedRtkReceiverWithAnOutage) {
  const std::string log = TempDir() + "/sim.log";
  const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "simw", {"--source", "sim", "--set", "sim.profile=rtk", "--set", "sim.seed=7",
                                                  "--set", "sim.outage=0.5 1.5", "--duration", "2.05",
                                                  "--set", "lost_timeout=0.5", "--origin", "52.0 4.37 0"}), "sim");
  ASSERT_EQ(Wait(p, 10), 0) << Slurp(p.err_path);
  const Log l = ReadLog(log, "simw");
  positioning::FixSimulatorConfig c = positioning::FixSimulatorConfig::Preset("rtk");
  c.seed = 7;
  c.outages.push_back({0.5, 1.5});
  positioning::FixSimulator sim(c);
  const auto good = l.Good();
  ASSERT_GE(good.size(), 8u);
  for (const auto& f : good) {
    const positioning::SimulatedFix e = sim.Next();
    EXPECT_EQ(f.fix_type, root_fix_t::FIX_RTK_FIXED);
    EXPECT_DOUBLE_EQ(f.p_local[0], e.p_W.x);
    EXPECT_DOUBLE_EQ(f.p_local[1], e.p_W.y);
    EXPECT_NEAR(f.sigma_local[0], e.sigma.x, 1e-12);
    EXPECT_LT(std::hypot(e.p_W.x - e.truth_W.x, e.p_W.y - e.truth_W.y), 0.15);
    // Age = publish - validity on the wall clock: at least the receiver's latency, more when the
    // machine is loaded (not a rate to assert).
    EXPECT_GE(f.age_s, c.latency_s - 0.01);
    EXPECT_LT(f.age_s, c.latency_s + 1.0);
  }
  // The outage: no fix valid inside it, and the gap was reported as lost.
  bool lost_inside = false;
  const int64_t t0 = good.front().utime;
  for (const auto& f : l.fixes) {
    const double t = 1e-6 * static_cast<double>(f.receive_utime - t0);
    if (f.fix_type == root_fix_t::FIX_NONE) lost_inside |= t > 0.9 && t < 1.7;
    else EXPECT_FALSE(1e-6 * static_cast<double>(f.utime - t0) > 0.45 && 1e-6 * static_cast<double>(f.utime - t0) < 1.45);
  }
  EXPECT_TRUE(lost_inside);
  EXPECT_GE(l.Counter("lost_events"), 1);
}

// Wide area: a wearer 7 km north and 7 km east of the site origin; the published geodetic position
// and the local one agree with GeographicLib's geodesic (double precision end to end).
TEST(Positiond, WearerTenKilometresFromTheOrigin) {
  const std::string log = TempDir() + "/far.log";
  const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "far", {"--source", "sim", "--set", "sim.profile=rtk", "--set", "sim.centre=7000 7000 0",
                                                  "--duration", "0.6", "--origin", "-33.8568 151.2153 0"}), "far");
  ASSERT_EQ(Wait(p, 10), 0) << Slurp(p.err_path);
  const auto good = ReadLog(log, "far").Good();
  ASSERT_GE(good.size(), 3u);
  positioning::SiteFrame site({-33.8568, 151.2153, 0});
  for (const auto& f : good) {
    const double local = std::hypot(f.p_local[0], f.p_local[1]);
    EXPECT_GT(local, 9800);
    const double geodesic = positioning::GeodesicDistance(site.origin(), {f.latitude_deg, f.longitude_deg, 0});
    EXPECT_NEAR(geodesic, local, 0.02) << "the local frame is a plane tangent at the origin; a tangent-plane point 9.9 km out is R*atan(s/R): ~8 mm shorter on the ellipsoid";
    const Vec3 back = site.Forward({f.latitude_deg, f.longitude_deg, f.height_m});
    EXPECT_NEAR(back.x, f.p_local[0], 1e-6);
    EXPECT_NEAR(back.y, f.p_local[1], 1e-6);
    EXPECT_NEAR(back.z, f.p_local[2], 1e-6);
  }
}

// A real gpsd on a private port, fed the skytraq log by mocap-nmea-replay, killed and restarted.
TEST(Positiond, RealGpsdThroughARestart) {
  const int gpsd_port = FreePort();
  const std::string port_file = TempDir() + "/feed.port", log = TempDir() + "/gpsd.log";
  const Proc replay = Spawn(MOCAP_NMEA_REPLAY_BIN, {"--port-file", port_file, "--loops", "0", "--speed", "4",
                                                     "--max-seconds", "30", Data("nmea/skytraq-dgps.log")}, "replay");
  std::string feed;
  for (int i = 0; i < 100 && feed.empty(); ++i) {
    std::this_thread::sleep_for(50ms);
    feed = Slurp(port_file);
  }
  ASSERT_FALSE(feed.empty()) << Slurp(replay.err_path);
  feed = std::to_string(std::stoi(feed));
  const std::vector<std::string> gpsd_args = {"-N", "-n", "-S", std::to_string(gpsd_port), "tcp://127.0.0.1:" + feed};
  Proc gpsd = Spawn("gpsd", gpsd_args, "gpsd1");
  std::this_thread::sleep_for(300ms);
  const Proc p = Spawn(MOCAP_POSITIOND_BIN, Args(log, "gps", {"--source", "gpsd", "--gpsd", "127.0.0.1:" + std::to_string(gpsd_port),
                                                  "--duration", "7", "--set", "serial.reopen_max=0.3"}), "positiond_gpsd");
  std::this_thread::sleep_for(2500ms);
  Stop(gpsd);
  std::this_thread::sleep_for(800ms);
  gpsd = Spawn("gpsd", gpsd_args, "gpsd2");
  ASSERT_EQ(Wait(p, 20), 0) << Slurp(p.err_path);
  Stop(gpsd);
  Stop(replay);
  const Log l = ReadLog(log, "gps");
  const auto good = l.Good();
  ASSERT_GE(good.size(), 4u) << Slurp(p.err_path) << Slurp(TempDir() + "/gpsd1.stderr");
  // Fixes on both sides of the restart.
  const int64_t restart_utime = good.front().receive_utime + 2000000;
  int before = 0, after = 0;
  for (const auto& f : good) (f.receive_utime < restart_utime ? before : after)++;
  EXPECT_GE(before, 2);
  EXPECT_GE(after, 2);
  EXPECT_GE(l.Counter("gpsd_reconnects"), 1);
  for (const auto& f : good) {
    EXPECT_EQ(f.source, "gpsd");
    EXPECT_EQ(f.fix_type, root_fix_t::FIX_DGPS);
    EXPECT_NEAR(f.latitude_deg, 44.0688, 1e-3);
    EXPECT_NEAR(f.longitude_deg, -121.3145, 1e-3);
    EXPECT_LT(std::hypot(f.p_local[0], f.p_local[1]), 5.0);
    EXPECT_TRUE(std::isfinite(f.sigma_local[0]) && f.sigma_local[0] > 0 && f.sigma_local[0] < 20)
        << f.sigma_local[0] << " " << f.sigma_local[1] << " " << f.sigma_local[2] << " at " << f.receive_utime;
    EXPECT_TRUE(f.num_satellites == -1 || f.num_satellites >= 4) << f.num_satellites;  // -1 before gpsd's first SKY
  }
}

TEST(Positiond, ConfigurationErrorsNameTheKey) {
  struct Case {
    std::vector<std::string> args;
    std::string key;
  } cases[] = {
      {{"--source", "radar"}, "source"},
      {{"--set", "sim.rate_hz=50"}, "sim.rate_hz"},
      {{"--origin", "95 0 0"}, "site.latitude"},
      {{"--origin", "1 2"}, "site.origin"},
      {{"--set", "antenna.segment=tail"}, "antenna.segment"},
      {{"--set", "uwb.min_quality=101"}, "uwb.min_quality"},
      {{"--set", "nmea.baud=1234"}, "nmea.baud"},
      {{"--set", "bogus=1"}, "bogus"},
  };
  for (const auto& c : cases) {
    const Proc p = Spawn(MOCAP_POSITIOND_BIN, c.args, "config");
    EXPECT_EQ(Wait(p, 10), 2) << c.key;
    EXPECT_NE(Slurp(p.err_path).find(c.key), std::string::npos) << Slurp(p.err_path);
  }
  const Proc h = Spawn(MOCAP_POSITIOND_BIN, {"--help"}, "help");
  EXPECT_EQ(Wait(h, 10), 0);
  const std::string help = Slurp(h.err_path);
  for (const char* k : {"site.origin", "antenna.lever_arm", "nmea.device", "gpsd.port", "uwb.heading", "sim.outage"})
    EXPECT_NE(help.find(k), std::string::npos) << k;
}

}  // namespace
