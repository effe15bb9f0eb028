// mocap-positiond: one wearer's root position fixes from gpsd, NMEA (serial port, pty or file), a
// DWM1001-style UWB tag or a simulated receiver, published as root_fix_t on MOCAP/<wearer>/FIX, with
// node_status_t on MOCAP/NODE/positiond-<wearer>. Thin shell: the parsing, the site frame and the
// simulator are mocap::positioning.
#include <fcntl.h>
#include <gps.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "mocap/io/udpm_receiver.h"
#include "mocap/common/channels.h"
#include "mocap/common/flags.h"
#include "mocap/common/key_value.h"
#include "mocap/common/segments.h"
#include "mocap/io/clock.h"
#include "mocap/io/data_dir.h"
#include "mocap/io/line_reader.h"
#include "mocap/link/auth.h"
#include <chrono>
#include "mocap/io/serial.h"
#include "mocap/io/throttled_log.h"
#include "mocap/node_status_t.hpp"
#include "mocap/positioning/fix_simulator.h"
#include "mocap/positioning/nmea.h"
#include "mocap/positioning/site_frame.h"
#include "mocap/positioning/uwb.h"
#include "mocap/sensor/bvh.h"
#include "mocap/simulation/simulated_wearer.h"
#include "mocap/root_fix_t.hpp"
#include "mocap/sensor_health_t.hpp"

using namespace mocap;
using namespace mocap::positioning;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using io::MonotonicUs;
using io::NowUtime;

// Sleeps in slices of at most 50 ms and returns early on SIGINT/SIGTERM: no pause outlives a stop.
void SleepUs(int64_t us) {
  const int64_t end = MonotonicUs() + std::max<int64_t>(0, us);
  for (int64_t left; !g_stop && (left = end - MonotonicUs()) > 0;)
    std::this_thread::sleep_for(std::chrono::microseconds(std::min<int64_t>(left, 50000)));
}

using Log = io::ThrottledLog;

// ---------------------------------------------------------------------------------------------
// Configuration

struct KeyDoc {
  const char* key;
  const char* doc;
};
const KeyDoc kKeys[] = {
    {"wearer", "wearer name, [A-Za-z0-9_-]{1,32} (default wearer1)"},
    {"source", "gpsd | nmea | uwb | sim (default sim)"},
    {"lcm_url", "LCM URL (default $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)"},
    {"channel_prefix", "text before MOCAP/ in every channel (default none)"},
    {"auth_key_file", "the site key ([siphash|blake2b] 64 hex digits in a file of mode 0600): every message published carries a MAC (default none: off)"},
    {"duration", "stop after this many seconds, 0 = until SIGINT/SIGTERM (default 0)"},
    {"health_period", "seconds between node_status_t messages (default 1)"},
    {"lost_timeout", "no usable fix for this long: publish FIX_NONE (each health period) and report lost, s (default 2)"},
    {"max_clock_offset", "a receiver time further than this from the host clock is not trusted: the fix is stamped with its receive time, s (default 5)"},
    {"site.origin", "'LAT LON HEIGHT' (deg, deg, m above the ellipsoid) or 'first' (the first good fix) (default first)"},
    {"antenna.segment", "segment carrying the antenna or tag (default head)"},
    {"antenna.lever_arm", "'X Y Z': antenna position in that segment's frame from its inboard end, m (default 0 0 0)"},
    {"nmea.device", "NMEA source: serial device, pty or regular file (gzip accepted) (default /dev/ttyUSB0)"},
    {"nmea.baud", "serial baud: 4800 9600 19200 38400 57600 115200 230400 460800 921600 (default 9600)"},
    {"nmea.pace", "regular file: 'realtime' (paced by the GGA times; a time that goes back or jumps more than 2 s\n"
                  "                        ahead restarts the pacing there) or 'fast' (default realtime)"},
    {"nmea.loop", "regular file: start again at the end (default false)"},
    {"serial.reopen_max", "longest backoff between reopen attempts of a serial device or gpsd, s (default 2)"},
    {"gpsd.host", "gpsd host (default 127.0.0.1)"},
    {"gpsd.port", "gpsd port (default 2947)"},
    {"uwb.device", "UWB tag: serial device, pty or regular file (default /dev/ttyACM0)"},
    {"uwb.baud", "serial baud (default 115200)"},
    {"uwb.start_command", "sent after opening a serial tag, '' for none; '\\r' is a carriage return (default '\\r\\rlec\\r')"},
    {"uwb.heading", "heading of the anchor frame's x axis, degrees clockwise from north (default 0)"},
    {"uwb.origin", "'N E D': the anchor frame's origin in the site frame, m (default 0 0 0)"},
    {"uwb.sigma", "1-sigma per axis of a quality-100 position, m; scaled by 100/quality (default 0.1)"},
    {"uwb.min_quality", "positions with a lower quality factor are counted and skipped, 0..100 (default 30)"},
    {"uwb.rate_hz", "regular file: lines with a position per second (default 10)"},
    {"sim.profile", "dgps | rtk: presets for the keys below (set it first) (default dgps)"},
    {"sim.rate_hz", "fix rate, 1..20 Hz (dgps 5, rtk 10)"},
    {"sim.latency", "fix latency, s (dgps 0.1, rtk 0.05)"},
    {"sim.sigma_h", "white error per horizontal axis, m (dgps 0.5, rtk 0.02)"},
    {"sim.sigma_v", "white vertical error, m (dgps 1, rtk 0.03)"},
    {"sim.sigma_vel", "white error of the reported (Doppler) velocity per horizontal axis, m/s (dgps 0.05, rtk 0.02; x1.5 vertical)"},
    {"sim.correlated_h", "Gauss-Markov error per horizontal axis, m (dgps 0.3, rtk 0.005)"},
    {"sim.tau", "Gauss-Markov time constant, s (default 30)"},
    {"sim.speed", "walking speed, m/s (default 1.4)"},
    {"sim.radius", "radius of the walked circle, m (default 30)"},
    {"sim.centre", "'N E D': the circle's centre in the site frame, m (default 0 30 0)"},
    {"sim.outage", "'T0 T1': no fixes in [T0, T1) s after start; repeatable"},
    {"sim.seed", "noise seed (default 1)"},
    {"sim.path", "circle (sim.speed, sim.radius, sim.centre) | wearer (the hips of a simulated wearer: the sim.gait ... sim.epoch keys below, the same values as the wearer's mocap-sensord daemons) (default circle)"},
};

std::string KeysHelp() {
  std::string s;
  for (const auto& k : kKeys) {
    std::string line = std::string("  ") + k.key;
    if (line.size() < 22) line += std::string(22 - line.size(), ' ');
    s += line + k.doc + "\n";
  }
  return s + simulation::WearerSimSpec::KeysHelp();
}

Vec3 ParseVec3(const std::string& v, const std::string& w) {
  std::istringstream in(v);
  Vec3 p;
  std::string rest;
  if (!(in >> p.x >> p.y >> p.z) || (in >> rest)) throw std::invalid_argument(w + ": want three numbers, got '" + v + "'");
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) throw std::invalid_argument(w + ": not finite");
  return p;
}

std::string Unescape(const std::string& s) {
  std::string o;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 1 < s.size() && (s[i + 1] == 'r' || s[i + 1] == 'n')) {
      o += s[i + 1] == 'r' ? '\r' : '\n';
      ++i;
    } else {
      o += s[i];
    }
  }
  return o;
}

struct Config {
  std::string wearer = "wearer1", source = "sim", lcm_url, channel_prefix, auth_key_file;
  double duration = 0, health_period = 1, lost_timeout = 2, max_clock_offset = 5;
  bool origin_first = true;
  Geodetic origin;
  std::string antenna_segment = "head";
  Vec3 lever_arm;
  std::string nmea_device = "/dev/ttyUSB0", nmea_pace = "realtime";
  int nmea_baud = 9600;
  bool nmea_loop = false;
  double reopen_max = 2;
  std::string gpsd_host = "127.0.0.1";
  int gpsd_port = 2947;
  std::string uwb_device = "/dev/ttyACM0", uwb_start = "\r\rlec\r";
  int uwb_baud = 115200, uwb_min_quality = 30;
  AnchorTransform uwb_transform;
  double uwb_sigma = 0.1, uwb_rate = 10;
  FixSimulatorConfig sim = FixSimulatorConfig::Preset("dgps");
  std::string sim_path = "circle";
  simulation::WearerSimSpec sim_wearer;

  void Set(const std::string& key, const std::string& v, const std::string& where) {
    const std::string w = where.empty() ? key : where + ": " + key;
    if (key == "wearer") wearer = v;
    else if (key == "source") source = v;
    else if (key == "lcm_url") lcm_url = v;
    else if (key == "channel_prefix") channel_prefix = v;
    else if (key == "auth_key_file") auth_key_file = v;
    else if (key == "duration") duration = ParseDouble(v, w);
    else if (key == "health_period") health_period = ParseDouble(v, w);
    else if (key == "lost_timeout") lost_timeout = ParseDouble(v, w);
    else if (key == "max_clock_offset") max_clock_offset = ParseDouble(v, w);
    else if (key == "site.origin") {
      if (v == "first") {
        origin_first = true;
      } else {
        const Vec3 o = ParseVec3(v, w);
        origin = {o.x, o.y, o.z};
        origin_first = false;
      }
    } else if (key == "antenna.segment") antenna_segment = v;
    else if (key == "antenna.lever_arm") lever_arm = ParseVec3(v, w);
    else if (key == "nmea.device") nmea_device = v;
    else if (key == "nmea.baud") nmea_baud = static_cast<int>(ParseLong(v, w));
    else if (key == "nmea.pace") nmea_pace = v;
    else if (key == "nmea.loop") nmea_loop = ParseBool(v, w);
    else if (key == "serial.reopen_max") reopen_max = ParseDouble(v, w);
    else if (key == "gpsd.host") gpsd_host = v;
    else if (key == "gpsd.port") gpsd_port = static_cast<int>(ParseLong(v, w));
    else if (key == "uwb.device") uwb_device = v;
    else if (key == "uwb.baud") uwb_baud = static_cast<int>(ParseLong(v, w));
    else if (key == "uwb.start_command") uwb_start = Unescape(v);
    else if (key == "uwb.heading") uwb_transform.heading_deg = ParseDouble(v, w);
    else if (key == "uwb.origin") uwb_transform.origin_W = ParseVec3(v, w);
    else if (key == "uwb.sigma") uwb_sigma = ParseDouble(v, w);
    else if (key == "uwb.min_quality") uwb_min_quality = static_cast<int>(ParseLong(v, w));
    else if (key == "uwb.rate_hz") uwb_rate = ParseDouble(v, w);
    else if (key == "sim.profile") {
      const uint64_t seed = sim.seed;
      const auto outages = sim.outages;
      try {
        sim = FixSimulatorConfig::Preset(v);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(w + ": '" + v + "' is not dgps or rtk");
      }
      sim.seed = seed;
      sim.outages = outages;
    } else if (key == "sim.rate_hz") sim.rate_hz = ParseDouble(v, w);
    else if (key == "sim.latency") sim.latency_s = ParseDouble(v, w);
    else if (key == "sim.sigma_h") sim.sigma_h = ParseDouble(v, w);
    else if (key == "sim.sigma_v") sim.sigma_v = ParseDouble(v, w);
    else if (key == "sim.sigma_vel") sim.sigma_vel = ParseDouble(v, w);
    else if (key == "sim.correlated_h") sim.correlated_h = ParseDouble(v, w);
    else if (key == "sim.tau") sim.tau_s = ParseDouble(v, w);
    else if (key == "sim.speed") sim.speed = ParseDouble(v, w);
    else if (key == "sim.radius") sim.radius = ParseDouble(v, w);
    else if (key == "sim.centre") sim.centre_W = ParseVec3(v, w);
    else if (key == "sim.outage") {
      std::istringstream in(v);
      FixSimulatorConfig::Outage o{};
      if (!(in >> o.t0 >> o.t1) || !(o.t1 > o.t0)) throw std::invalid_argument(w + ": want 'T0 T1' with T0 < T1, got '" + v + "'");
      sim.outages.push_back(o);
    } else if (key == "sim.seed") sim.seed = static_cast<uint64_t>(ParseLong(v, w));
    else if (key == "sim.path") sim_path = v;
    else if (key.rfind("sim.", 0) == 0 && sim_wearer.Set(key.substr(4), v, w)) {
    } else throw std::invalid_argument(w + ": unknown key (see --help)");
  }

  void Validate() const {
    auto bad = [](const std::string& key, const std::string& why) { throw std::invalid_argument(key + ": " + why); };
    if (!channels::IsValidWearerName(wearer)) bad("wearer", "'" + wearer + "' is not [A-Za-z0-9_-]{1,32}");
    if (source != "gpsd" && source != "nmea" && source != "uwb" && source != "sim")
      bad("source", "'" + source + "' is not gpsd, nmea, uwb or sim");
    if (!(duration >= 0)) bad("duration", "must be >= 0");
    if (!lcm_url.empty()) io::ValidateLcmUrl(lcm_url);
    if (!(health_period > 0)) bad("health_period", "must be > 0");
    if (!(lost_timeout > 0)) bad("lost_timeout", "must be > 0");
    if (!(max_clock_offset > 0)) bad("max_clock_offset", "must be > 0");
    if (!origin_first) SiteFrame check(origin);  // throws naming site.latitude / site.longitude
    if (!SegmentFromName(antenna_segment)) bad("antenna.segment", "unknown segment '" + antenna_segment + "'");
    if (!io::IsSupportedBaud(nmea_baud)) bad("nmea.baud", std::to_string(nmea_baud) + " is not a supported rate");
    if (!io::IsSupportedBaud(uwb_baud)) bad("uwb.baud", std::to_string(uwb_baud) + " is not a supported rate");
    if (nmea_pace != "realtime" && nmea_pace != "fast") bad("nmea.pace", "'" + nmea_pace + "' is not realtime or fast");
    if (!(reopen_max > 0)) bad("serial.reopen_max", "must be > 0");
    if (gpsd_port < 1 || gpsd_port > 65535) bad("gpsd.port", "must be in 1..65535");
    if (!(uwb_sigma > 0)) bad("uwb.sigma", "must be > 0");
    if (uwb_min_quality < 0 || uwb_min_quality > 100) bad("uwb.min_quality", "must be in 0..100");
    if (!(uwb_rate > 0 && uwb_rate <= 1000)) bad("uwb.rate_hz", "must be in (0, 1000]");
    sim.Validate();
    if (sim_path != "circle" && sim_path != "wearer") bad("sim.path", "'" + sim_path + "' is not circle or wearer");
    sim_wearer.Validate();
  }

  std::string Dump() const {
    std::ostringstream o;
    o.precision(12);
    o << "# mocap-positiond effective configuration\nwearer = " << wearer << "\nsource = " << source
      << "\nlcm_url = " << lcm_url << "\nchannel_prefix = " << channel_prefix << "\nauth_key_file = " << auth_key_file
      << "\nduration = " << duration
      << "\nhealth_period = " << health_period << "\nlost_timeout = " << lost_timeout
      << "\nmax_clock_offset = " << max_clock_offset << "\nsite.origin = ";
    if (origin_first) o << "first";
    else o << origin.latitude_deg << " " << origin.longitude_deg << " " << origin.height_m;
    o << "\nantenna.segment = " << antenna_segment << "\nantenna.lever_arm = " << lever_arm.x << " " << lever_arm.y << " "
      << lever_arm.z << "\nnmea.device = " << nmea_device << "\nnmea.baud = " << nmea_baud << "\nnmea.pace = " << nmea_pace
      << "\nnmea.loop = " << (nmea_loop ? "true" : "false") << "\nserial.reopen_max = " << reopen_max
      << "\ngpsd.host = " << gpsd_host << "\ngpsd.port = " << gpsd_port << "\nuwb.device = " << uwb_device
      << "\nuwb.baud = " << uwb_baud << "\nuwb.heading = " << uwb_transform.heading_deg << "\nuwb.origin = "
      << uwb_transform.origin_W.x << " " << uwb_transform.origin_W.y << " " << uwb_transform.origin_W.z
      << "\nuwb.sigma = " << uwb_sigma << "\nuwb.min_quality = " << uwb_min_quality << "\nuwb.rate_hz = " << uwb_rate
      << "\nsim.rate_hz = " << sim.rate_hz << "\nsim.latency = " << sim.latency_s << "\nsim.sigma_h = " << sim.sigma_h
      << "\nsim.sigma_v = " << sim.sigma_v << "\nsim.sigma_vel = " << sim.sigma_vel << "\nsim.correlated_h = " << sim.correlated_h << "\nsim.tau = " << sim.tau_s
      << "\nsim.speed = " << sim.speed << "\nsim.radius = " << sim.radius << "\nsim.centre = " << sim.centre_W.x << " "
      << sim.centre_W.y << " " << sim.centre_W.z << "\nsim.seed = " << sim.seed << "\nsim.path = " << sim_path << "\n"
      << sim_wearer.Dump();
    for (const auto& x : sim.outages) o << "sim.outage = " << x.t0 << " " << x.t1 << "\n";
    return o.str();
  }
};

// ---------------------------------------------------------------------------------------------
// Counters (reported in node_status_t)

struct Counters {
  std::map<std::string, int64_t> c;
  std::string last_error;
  void Add(const std::string& name, int64_t n = 1) { c[name] += n; }
};

// ---------------------------------------------------------------------------------------------
// A line source: a serial device / pty (raw, reopened with backoff when it goes away) or a regular
// file (read to the end; optionally looped).

class LineSource {
 public:
  LineSource(std::string path, int baud, double reopen_max, std::string start_command, bool loop, Counters* c, Log* log)
      : path_(std::move(path)), baud_(baud), reopen_max_(reopen_max), start_(std::move(start_command)), loop_(loop),
        counters_(c), log_(log) {
    struct stat st{};
    is_file_ = stat(path_.c_str(), &st) == 0 && S_ISREG(st.st_mode);
    if (is_file_) file_ = std::make_unique<io::LineReader>(path_);  // throws with the path
    else if (!Open()) next_try_ = MonotonicUs() + 100000;
  }
  ~LineSource() {
    if (fd_ >= 0) close(fd_);
  }
  bool is_file() const { return is_file_; }
  bool connected() const { return is_file_ || fd_ >= 0; }

  /// One line (without CR/LF); false after ~100 ms without one; *eof at the end of a non-looped file.
  bool Next(std::string* line, bool* eof) {
    *eof = false;
    if (is_file_) {
      if (file_->Next(line)) return true;
      if (!loop_) {
        *eof = true;
        return false;
      }
      file_ = std::make_unique<io::LineReader>(path_);
      counters_->Add("file_loops");
      return file_->Next(line);
    }
    if (fd_ < 0) {
      const int64_t now = MonotonicUs();
      if (now < next_try_) {
        SleepUs(std::min<int64_t>(next_try_ - now, 100000));
        return false;
      }
      if (!Open()) {
        backoff_ = std::min(backoff_ * 2, reopen_max_);
        next_try_ = MonotonicUs() + static_cast<int64_t>(backoff_ * 1e6);
        return false;
      }
      counters_->Add("reopens");
      log_->Info("reopened " + path_);
    }
    while (true) {
      std::string why;
      switch (lines_.Next(fd_, line, &why)) {
        case io::SerialLines::Status::kLine: return true;
        case io::SerialLines::Status::kNothing: return false;
        case io::SerialLines::Status::kOverlong: counters_->Add("overlong_lines"); continue;  // garbage without line ends
        case io::SerialLines::Status::kLost: Lost(why); return false;
      }
    }
  }

 private:
  bool Open() {
    std::string error;
    const int fd = io::OpenRawSerial(path_, baud_, &error);
    if (fd < 0) {
      counters_->last_error = error;
      log_->Warn("open", error + "; retrying");
      return false;
    }
    fd_ = fd;
    lines_.Clear();
    backoff_ = 0.1;
    if (!start_.empty() && write(fd_, start_.data(), start_.size()) < 0)
      log_->Warn("write", "write " + path_ + ": " + std::strerror(errno));
    return true;
  }
  void Lost(const std::string& why) {
    counters_->last_error = path_ + ": " + why + "; reopening";
    counters_->Add("device_lost");
    log_->Warn("lost", counters_->last_error);
    close(fd_);
    fd_ = -1;
    backoff_ = 0.1;
    next_try_ = MonotonicUs() + 100000;
  }

  std::string path_;
  int baud_;
  double reopen_max_;
  std::string start_;
  bool loop_;
  Counters* counters_;
  Log* log_;
  bool is_file_ = false;
  std::unique_ptr<io::LineReader> file_;
  int fd_ = -1;
  io::SerialLines lines_{4096};
  double backoff_ = 0.1;
  int64_t next_try_ = 0;
};

// ---------------------------------------------------------------------------------------------
// The publisher: site frame, lever arm, lost detection, status.

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Fix {
  int64_t utime = 0;  // validity; 0 = use the receive time
  int8_t type = root_fix_t::FIX_NONE;
  bool have_geodetic = false;
  Geodetic g;
  bool have_local = false;
  Vec3 p_W, sigma{kNaN, kNaN, kNaN}, v_W{kNaN, kNaN, kNaN};
  double dgps_age = kNaN, hdop = kNaN;
  int dgps_station = -1, satellites = -1;
};

class Publisher {
 public:
  Publisher(const Config& c, lcm::LCM* lcm, Counters* counters, Log* log)
      : c_(c), lcm_(lcm), counters_(counters), log_(log), channel_(channels::Fix(c.wearer, c.channel_prefix)),
        status_channel_(channels::NodeStatus("positiond-" + c.wearer, c.channel_prefix)),
        segment_(static_cast<int8_t>(*SegmentFromName(c.antenna_segment))) {
    if (!c.origin_first) site_ = std::make_unique<SiteFrame>(c.origin);
    last_good_mono_ = MonotonicUs();
  }

  void Publish(Fix f) {
    const int64_t now = NowUtime();
    root_fix_t m{};
    m.receive_utime = now;
    m.utime = f.utime;
    if (m.utime == 0 || std::fabs(1e-6 * static_cast<double>(m.utime - now)) > c_.max_clock_offset) {
      if (m.utime != 0) counters_->Add("clock_offset");
      m.utime = now;
    }
    m.wearer = c_.wearer;
    m.source = c_.source;
    m.fix_type = f.type;
    m.antenna_segment = segment_;
    for (int i = 0; i < 3; ++i) m.lever_arm[i] = c_.lever_arm[i];
    const bool good = f.type != root_fix_t::FIX_NONE && (f.have_geodetic || f.have_local);
    if (good && f.have_geodetic && !site_) {
      site_ = std::make_unique<SiteFrame>(f.g);
      log_->Info("site origin from the first fix: " + std::to_string(f.g.latitude_deg) + " " +
                 std::to_string(f.g.longitude_deg) + " " + std::to_string(f.g.height_m));
    }
    if (good) {
      if (!f.have_local) f.p_W = site_->Forward(f.g);
      if (!f.have_geodetic && site_) {
        f.g = site_->Reverse(f.p_W);
        f.have_geodetic = true;
      }
    }
    m.latitude_deg = good && f.have_geodetic ? f.g.latitude_deg : kNaN;
    m.longitude_deg = good && f.have_geodetic ? f.g.longitude_deg : kNaN;
    m.height_m = good && f.have_geodetic ? f.g.height_m : kNaN;
    for (int i = 0; i < 3; ++i) {
      m.p_local[i] = good ? f.p_W[i] : kNaN;
      m.sigma_local[i] = good ? f.sigma[i] : kNaN;
      m.v_local[i] = good ? f.v_W[i] : kNaN;
    }
    m.age_s = static_cast<float>(1e-6 * static_cast<double>(m.receive_utime - m.utime));
    m.dgps_age_s = static_cast<float>(f.dgps_age);
    m.dgps_station = f.dgps_station;
    m.num_satellites = static_cast<int16_t>(f.satellites);
    m.hdop = static_cast<float>(f.hdop);
    Send(channel_, m);
    counters_->Add(good ? "fixes_published" : "no_fix_published");
    if (good) {
      last_good_mono_ = MonotonicUs();
      if (lost_) log_->Info("fix regained");
      lost_ = false;
    }
  }

  /// Called often: lost detection and the status message.
  void Tick(bool force_status = false) {
    const int64_t mono = MonotonicUs();
    if (mono - last_good_mono_ > static_cast<int64_t>(c_.lost_timeout * 1e6) && mono - last_none_mono_ > static_cast<int64_t>(c_.health_period * 1e6)) {
      if (!lost_) {
        counters_->Add("lost_events");
        log_->Warn("lostfix", "no usable fix for " + std::to_string(c_.lost_timeout) + " s: reporting FIX_NONE");
      }
      lost_ = true;
      last_none_mono_ = mono;
      Publish(Fix{});
    }
    if (force_status || mono - last_status_mono_ >= static_cast<int64_t>(c_.health_period * 1e6)) {
      last_status_mono_ = mono;
      node_status_t s{};
      s.utime = NowUtime();
      s.node = "positiond-" + c_.wearer;
      s.pid = static_cast<int32_t>(getpid());
      s.state = lost_ ? (connected_ ? sensor_health_t::STATE_NO_DATA : sensor_health_t::STATE_REOPENING)
                      : (degraded_ ? sensor_health_t::STATE_DEGRADED : sensor_health_t::STATE_OK);
      for (const auto& [k, v] : counters_->c) {
        s.counter_names.push_back(k);
        s.counter_values.push_back(v);
      }
      s.num_counters = static_cast<int32_t>(s.counter_names.size());
      s.last_error = counters_->last_error;
      Send(status_channel_, s);
      degraded_ = false;
    }
  }
  void SetConnected(bool c) { connected_ = c; }
  void Degraded() { degraded_ = true; }
  void SetAuth(link::MessageAuth* a) { auth_ = a; }

 private:
  // Every message out through here: signed with the site key when there is one.
  template <typename Msg>
  void Send(const std::string& channel, const Msg& m) {
    if (!auth_ || !auth_->enabled()) {
      lcm_->publish(channel, &m);
      return;
    }
    const std::string bytes = auth_->Encode(channel, m);
    lcm_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }
  link::MessageAuth* auth_ = nullptr;
  const Config& c_;
  lcm::LCM* lcm_;
  Counters* counters_;
  Log* log_;
  std::string channel_, status_channel_;
  int8_t segment_;
  std::unique_ptr<SiteFrame> site_;
  int64_t last_good_mono_ = 0, last_none_mono_ = 0, last_status_mono_ = 0;
  bool lost_ = false, connected_ = true, degraded_ = false;
};

bool Deadline(const Config& c, int64_t start_mono) {
  return g_stop || (c.duration > 0 && MonotonicUs() - start_mono >= static_cast<int64_t>(c.duration * 1e6));
}

int8_t FromFixType(FixType t) { return static_cast<int8_t>(t); }

// ---------------------------------------------------------------------------------------------
// Sources

void RunNmea(const Config& c, Publisher* pub, Counters* counters, Log* log, int64_t start) {
  LineSource src(c.nmea_device, c.nmea_baud, c.reopen_max, "", c.nmea_loop, counters, log);
  NmeaParser parser;
  NmeaParser::Counters reported{};
  const bool pace = src.is_file() && c.nmea_pace == "realtime";
  double first_tod = -1, last_tod = -1;
  constexpr double kMaxPaceGapS = 2.0;
  int64_t pace_start = 0;
  std::string line;
  while (!Deadline(c, start)) {
    bool eof = false;
    const bool got = src.Next(&line, &eof);
    pub->SetConnected(src.connected());
    if (eof) break;
    if (got) {
      GnssFix g;
      bool have = false;
      const SentenceResult r = parser.Feed(line, &g, &have);
      if (r != SentenceResult::kUsed && r != SentenceResult::kIgnored && r != SentenceResult::kNotNmea) {
        counters->last_error = std::string("NMEA ") + SentenceResultName(r) + ": " + line.substr(0, 80);
        log->Warn(SentenceResultName(r), counters->last_error);
        pub->Degraded();
      }
      if (have) {
        if (pace) {  // a recording: keep the receiver's epoch spacing
          // A time that goes back, or jumps ahead by more than kMaxPaceGapS (a recording with a
          // hole, midnight, a corrupt time), restarts the pacing there instead of sleeping the gap.
          const double gap = g.time_of_day_s - last_tod;
          if (first_tod < 0 || !(gap >= 0 && gap <= kMaxPaceGapS)) {
            if (first_tod >= 0) log->Warn("time_jump", "NMEA time jumps " + std::to_string(gap) + " s: paced from here");
            first_tod = g.time_of_day_s;
            pace_start = MonotonicUs();
          }
          last_tod = g.time_of_day_s;
          const int64_t due = pace_start + static_cast<int64_t>((g.time_of_day_s - first_tod) * 1e6);
          while (!Deadline(c, start) && MonotonicUs() < due) SleepUs(std::min<int64_t>(due - MonotonicUs(), 50000));
        }
        Fix f;
        f.utime = src.is_file() ? 0 : (g.utc_us > 0 ? g.utc_us : 0);
        f.type = FromFixType(g.type);
        if (g.type != FixType::kNone) {
          f.have_geodetic = true;
          f.g = {g.latitude_deg, g.longitude_deg, g.height_m};
          f.sigma = {g.sigma_n, g.sigma_e, g.sigma_d};
          for (int i = 0; i < 3; ++i)
            if (!(f.sigma[i] > 0)) f.sigma[i] = kNaN;
          if (g.speed_mps >= 0 && g.course_deg >= 0) {
            const double a = g.course_deg * M_PI / 180;
            f.v_W = {g.speed_mps * std::cos(a), g.speed_mps * std::sin(a), kNaN};
          }
          f.dgps_age = g.dgps_age_s >= 0 ? g.dgps_age_s : kNaN;
          f.dgps_station = g.dgps_station;
          f.satellites = g.satellites;
          f.hdop = g.hdop > 0 ? g.hdop : kNaN;
        }
        pub->Publish(f);
      }
      const auto& k = parser.counters();
      counters->Add("nmea_used", k.used - reported.used);
      counters->Add("nmea_ignored", k.ignored - reported.ignored);
      counters->Add("nmea_not_nmea", k.not_nmea - reported.not_nmea);
      counters->Add("nmea_no_checksum", k.no_checksum - reported.no_checksum);
      counters->Add("nmea_bad_checksum", k.bad_checksum - reported.bad_checksum);
      counters->Add("nmea_malformed", k.malformed - reported.malformed);
      counters->Add("nmea_no_fix_epochs", k.no_fix - reported.no_fix);
      reported = k;
    }
    pub->Tick();
  }
}

void RunUwb(const Config& c, Publisher* pub, Counters* counters, Log* log, int64_t start) {
  LineSource src(c.uwb_device, c.uwb_baud, c.reopen_max, c.uwb_start, false, counters, log);
  std::string line;
  const int64_t period = static_cast<int64_t>(1e6 / c.uwb_rate);
  int64_t next = MonotonicUs();
  while (!Deadline(c, start)) {
    bool eof = false;
    const bool got = src.Next(&line, &eof);
    pub->SetConnected(src.connected());
    if (eof) break;
    if (got) {
      UwbPosition u;
      const UwbResult r = ParseUwbLine(line, &u);
      if (r == UwbResult::kMalformed) {
        counters->Add("uwb_malformed");
        counters->last_error = "UWB malformed: " + line.substr(0, 80);
        log->Warn("uwb_malformed", counters->last_error);
        pub->Degraded();
      } else if (r == UwbResult::kRangesOnly) {
        counters->Add("uwb_ranges_only");
      } else if (r == UwbResult::kIgnored) {
        counters->Add("uwb_ignored");
      } else if (u.quality < c.uwb_min_quality) {
        counters->Add("uwb_low_quality");
      } else {
        if (src.is_file()) {
          SleepUs(next - MonotonicUs());
          next += period;
        }
        Fix f;
        f.type = root_fix_t::FIX_UWB;
        f.have_local = true;
        f.p_W = c.uwb_transform.ToSite(u.p_A);
        const double s = c.uwb_sigma * 100.0 / std::max(u.quality, 1);
        f.sigma = {s, s, 2 * s};
        f.satellites = u.anchors;
        pub->Publish(f);
        counters->Add("uwb_positions");
      }
    }
    pub->Tick();
  }
}

void RunSim(const Config& c, Publisher* pub, int64_t start) {
  FixSimulatorConfig sc = c.sim;
  int64_t t0_utime = NowUtime(), t0_mono = MonotonicUs();
  std::shared_ptr<simulation::SimulatedWearer> wearer;
  if (c.sim_path == "wearer") {
    const sensor::BvhClip clip = sensor::ParseBvh(io::ReadFile(c.sim_wearer.ClipFile(io::DataDir())));
    wearer = std::make_shared<simulation::SimulatedWearer>(clip, c.sim_wearer.script, c.sim_wearer.CycleMin(),
                                                        c.sim_wearer.CycleMax());
    sc.trajectory = [wearer](double t) { return wearer->Root(t); };
    sc.trajectory_velocity = [wearer](double t) { return wearer->RootVelocity(t); };
  }
  if (c.sim_wearer.epoch_utime > 0) {
    // On the wearer's clock: fixes are valid at epoch + k / rate, the first one from now on.
    const int64_t now_utime = NowUtime();
    t0_mono = MonotonicUs() - (now_utime - c.sim_wearer.epoch_utime);
    t0_utime = c.sim_wearer.epoch_utime;
    sc.t_first = std::max(0.0, (now_utime - t0_utime) * 1e-6);
  }
  FixSimulator sim(sc);
  SimulatedFix next = sim.Next();
  while (!Deadline(c, start)) {
    const int64_t due = t0_mono + static_cast<int64_t>(next.t_available * 1e6);
    const int64_t now = MonotonicUs();
    if (now < due) {
      SleepUs(std::min<int64_t>(due - now, 50000));
      pub->Tick();
      continue;
    }
    Fix f;
    f.utime = t0_utime + static_cast<int64_t>(next.t_valid * 1e6);
    f.type = FromFixType(next.type);
    f.have_local = true;
    f.p_W = next.p_W;
    f.sigma = next.sigma;
    f.v_W = next.v_W;
    f.satellites = 12;
    pub->Publish(f);
    pub->Tick();
    next = sim.Next();
  }
}

int8_t GpsdFixType(const gps_fix_t& fix) {
  if (fix.mode < MODE_2D) return root_fix_t::FIX_NONE;
  switch (fix.status) {
    case STATUS_DGPS_FIX: return root_fix_t::FIX_DGPS;
    case STATUS_RTK_FIX: return root_fix_t::FIX_RTK_FIXED;
    case STATUS_RTK_FLT: return root_fix_t::FIX_RTK_FLOAT;
    case STATUS_DR:
    case STATUS_GNSSDR: return root_fix_t::FIX_ESTIMATED;
    case STATUS_SIM: return root_fix_t::FIX_SIMULATED;
    default: return fix.mode == MODE_2D ? root_fix_t::FIX_2D : root_fix_t::FIX_3D;
  }
}

// Range error (UERE) by fix type, m: the same table as the NMEA parser's HDOP-derived sigmas.
double UereForType(int8_t t) {
  switch (t) {
    case root_fix_t::FIX_DGPS: return 0.7;
    case root_fix_t::FIX_RTK_FLOAT: return 0.25;
    case root_fix_t::FIX_RTK_FIXED: return 0.015;
    default: return 5.0;
  }
}

void RunGpsd(const Config& c, Publisher* pub, Counters* counters, Log* log, int64_t start) {
  const std::string port = std::to_string(c.gpsd_port);
  double backoff = 0.1;
  bool ever = false;
  while (!Deadline(c, start)) {
    gps_data_t d{};
    if (gps_open(c.gpsd_host.c_str(), port.c_str(), &d) != 0) {
      counters->last_error = "gpsd " + c.gpsd_host + ":" + port + ": " + gps_errstr(errno);
      log->Warn("gpsd_open", counters->last_error + "; retrying");
      pub->SetConnected(false);
      const int64_t until = MonotonicUs() + static_cast<int64_t>(backoff * 1e6);
      while (MonotonicUs() < until && !Deadline(c, start)) {
        pub->Tick();
        SleepUs(50000);
      }
      backoff = std::min(backoff * 2, c.reopen_max);
      continue;
    }
    if (ever) counters->Add("gpsd_reconnects");
    ever = true;
    log->Info("connected to gpsd " + c.gpsd_host + ":" + port);
    gps_stream(&d, WATCH_ENABLE | WATCH_JSON, nullptr);
    pub->SetConnected(true);
    backoff = 0.1;
    timespec last_time{};
    while (!Deadline(c, start)) {
      pub->Tick();
      if (!gps_waiting(&d, 100000)) continue;
      errno = 0;
      if (gps_read(&d, nullptr, 0) < 0) {
        counters->last_error = "gpsd read failed (gpsd gone?); reconnecting";
        log->Warn("gpsd_read", counters->last_error);
        break;
      }
      if (!(d.set & MODE_SET)) continue;
      const gps_fix_t& x = d.fix;
      if ((d.set & TIME_SET) && x.time.tv_sec == last_time.tv_sec && x.time.tv_nsec == last_time.tv_nsec) continue;
      if (!(d.set & TIME_SET) && x.mode >= MODE_2D) continue;  // a TPV without time is not an epoch
      last_time = x.time;
      counters->Add("gpsd_tpv");
      Fix f;
      f.type = GpsdFixType(x);
      if (d.set & TIME_SET) f.utime = static_cast<int64_t>(x.time.tv_sec) * 1000000 + x.time.tv_nsec / 1000;
      if (f.type != root_fix_t::FIX_NONE && std::isfinite(x.latitude) && std::isfinite(x.longitude)) {
        f.have_geodetic = true;
        f.g = {x.latitude, x.longitude, std::isfinite(x.altHAE) ? x.altHAE : 0.0};
        // gpsd's epx/epy/epv are 95 % figures: 1-sigma = /1.96 (per axis).
        // 1-sigma per horizontal axis: gpsd's epy/epx, else its eph (2D, ~95 %: / 2.45), else HDOP
        // times the fix type's range error, else that range error alone (the first TPV after a
        // connect can come before gpsd has seen GST or the DOPs).
        const double uere = UereForType(f.type);
        const double from_dop = std::isfinite(d.dop.hdop) && d.dop.hdop > 0 ? d.dop.hdop * uere / std::sqrt(2.0) : uere;
        const double fallback = std::isfinite(x.eph) && x.eph > 0 ? x.eph / 2.45 : from_dop;
        f.sigma = {std::isfinite(x.epy) && x.epy > 0 ? x.epy / 1.96 : fallback,
                   std::isfinite(x.epx) && x.epx > 0 ? x.epx / 1.96 : fallback,
                   std::isfinite(x.epv) && x.epv > 0 ? x.epv / 1.96 : 1.5 * fallback};
        if (std::isfinite(x.speed) && std::isfinite(x.track)) {
          const double a = x.track * M_PI / 180;
          f.v_W = {x.speed * std::cos(a), x.speed * std::sin(a), std::isfinite(x.climb) ? -x.climb : kNaN};
        }
        f.dgps_age = std::isfinite(x.dgps_age) && x.dgps_age >= 0 ? x.dgps_age : kNaN;
        f.dgps_station = x.dgps_station;
        f.satellites = d.satellites_used > 0 ? d.satellites_used : -1;  // 0 until gpsd's first SKY
        f.hdop = std::isfinite(d.dop.hdop) ? d.dop.hdop : kNaN;
      } else {
        f.type = root_fix_t::FIX_NONE;
      }
      pub->Publish(f);
    }
    gps_stream(&d, WATCH_DISABLE, nullptr);
    gps_close(&d);
    pub->SetConnected(false);
  }
}

constexpr const char* kSummary =
    "One wearer's root position: reads gpsd, NMEA 0183 (serial port, pty or file), a DWM1001-style UWB tag\n"
    "(lec/lep lines) or a simulated DGPS/RTK receiver, puts it in the site frame (NED, GeographicLib\n"
    "LocalCartesian) and publishes root_fix_t on MOCAP/<wearer>/FIX and node_status_t on\n"
    "MOCAP/NODE/positiond-<wearer>. Keys come from --config FILE, then flags (--set KEY=VALUE sets any key).";

}  // namespace

int main(int argc, char** argv) {
  FlagParser flags("mocap-positiond", kSummary);
  flags.AddExit(exit_code::kOk, "stopped by SIGINT/SIGTERM, after duration or at the end of a file");
  flags.AddExit(exit_code::kFailure, "a runtime error");
  flags.AddExit(exit_code::kUsage, "bad flags or configuration (the message names the key)");
  std::vector<std::pair<std::string, std::string>> sets;
  std::string config_file;
  bool dump = false ;
  auto set = [&](const char* key) { return [&sets, key](const std::string& v) { sets.emplace_back(key, v); }; };
  flags.AddString("config", 'c', &config_file, "FILE", "configuration file (key = value lines)");
  flags.AddCustom("lcm-url", 'l', "URL", "key lcm_url", set("lcm_url"));
  flags.AddCustom("wearer", 'w', "NAME", "key wearer", set("wearer"));
  flags.AddCustom("source", 0, "gpsd|nmea|uwb|sim", "key source", set("source"));
  flags.AddCustom("device", 'd', "PATH", "key nmea.device or uwb.device (by source)", set("device"));
  flags.AddCustom("gpsd", 0, "HOST:PORT", "keys gpsd.host and gpsd.port", set("gpsd"));
  flags.AddCustom("origin", 0, "'LAT LON H'|first", "key site.origin", set("site.origin"));
  flags.AddCustom("duration", 0, "S", "key duration", set("duration"));
  flags.AddCustom("prefix", 0, "TEXT", "key channel_prefix", set("channel_prefix"));
  flags.AddKeyValue("set", 0, "KEY=VALUE", "set any configuration key (repeatable)",
                    [&](const std::string& k, const std::string& v) { sets.emplace_back(k, v); });
  flags.AddBool("dump-config", 0, &dump, "print the effective configuration and exit");
  flags.SetEpilog("Configuration keys:\n" + KeysHelp());
  Config cfg;
  try {
    flags.ParseOrExit(argc, argv);
    if (!config_file.empty()) {
      for (const auto& kv : ParseKeyValues(io::ReadFile(config_file), config_file)) cfg.Set(kv.key, kv.value, kv.where);
    }
    std::optional<std::string> device;  // applied last: its key depends on the source
    for (const auto& [k, v] : sets) {
      if (k == "device") {
        device = v;
      } else if (k == "gpsd") {
        const size_t colon = v.rfind(':');
        if (colon == std::string::npos) throw std::invalid_argument("--gpsd: want HOST:PORT, got '" + v + "'");
        cfg.Set("gpsd.host", v.substr(0, colon), "--gpsd");
        cfg.Set("gpsd.port", v.substr(colon + 1), "--gpsd");
      } else {
        cfg.Set(k, v, "");
      }
    }
    if (device) cfg.Set(cfg.source == "uwb" ? "uwb.device" : "nmea.device", *device, "--device");
    cfg.Validate();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mocap-positiond: %s\n", e.what());
    return 2;
  }
  if (dump) {
    std::printf("%s", cfg.Dump().c_str());
    return 0;
  }
  signal(SIGINT, OnSignal);
  signal(SIGTERM, OnSignal);
  signal(SIGPIPE, SIG_IGN);
  try {
    lcm::LCM lcm(cfg.lcm_url);
    if (!lcm.good()) {
      std::fprintf(stderr, "mocap-positiond: cannot create LCM (lcm_url '%s'): is there a multicast route?\n", cfg.lcm_url.c_str());
      return 1;
    }
    Log log("mocap-positiond");
    Counters counters;
    Publisher pub(cfg, &lcm, &counters, &log);
    link::MessageAuth auth;
    if (!cfg.auth_key_file.empty()) {
      try {
        auth = link::MessageAuth(link::ParseSiteKey(io::ReadSecretFile(cfg.auth_key_file)), "positiond/" + cfg.wearer,
                                 static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                                           std::chrono::system_clock::now().time_since_epoch())
                                                           .count()));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "mocap-positiond: auth_key_file: %s\n", e.what());
        return 2;
      }
      pub.SetAuth(&auth);
    }
    const int64_t start = MonotonicUs();
    log.Info("wearer " + cfg.wearer + ", source " + cfg.source + ", publishing on " + channels::Fix(cfg.wearer, cfg.channel_prefix));
    if (cfg.source == "nmea") RunNmea(cfg, &pub, &counters, &log, start);
    else if (cfg.source == "uwb") RunUwb(cfg, &pub, &counters, &log, start);
    else if (cfg.source == "gpsd") RunGpsd(cfg, &pub, &counters, &log, start);
    else RunSim(cfg, &pub, start);
    pub.Tick(true);
    std::string summary;
    for (const auto& [k, v] : counters.c) summary += " " + k + "=" + std::to_string(v);
    log.Info("stopped:" + summary);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mocap-positiond: %s\n", e.what());
    return 1;
  }
  return 0;
}
