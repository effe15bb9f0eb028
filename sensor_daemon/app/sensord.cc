#include "sensord.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <poll.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <iomanip>
#include <cstring>
#include <ctime>
#include <deque>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "mocap/io/udpm_receiver.h"
#include "mocap/common/channels.h"
#include "mocap/common/csv.h"
#include "mocap/common/limits.h"
#include "mocap/common/number.h"
#include "mocap/common/key_value.h"
#include "mocap/io/line_reader.h"
#include "mocap/io/serial.h"
#include "mocap/sensor/bvh.h"
#include "mocap/sensor/line_protocol.h"
#include "mocap/sensor/device_clock.h"
#include "mocap/sensor/iio.h"
#include "mocap/sensor/xio_recording.h"
#include "mocap/sensor/ximu3_protocol.h"
#include "mocap/sensor/xsens_export.h"

namespace mocap::sensord {


// ---------------------------------------------------------------------------------------------
// Config

namespace {
struct KeyDoc {
  const char* key;
  const char* doc;
};
const KeyDoc kKeys[] = {
    {"sensor_id", "unique sensor id (default <wearer>-<segment>)"},
    {"wearer", "wearer name, [A-Za-z0-9_-]{1,32} (default wearer1)"},
    {"segment", "segment the sensor is on: pelvis chest head l_upper_arm l_forearm l_hand r_upper_arm r_forearm r_hand l_thigh l_shank l_foot r_thigh r_shank r_foot (default pelvis)"},
    {"source", "sim | serial | replay | xsens | xio | ximu3 | iio (default sim)"},
    {"calibration", "calibration file, 'none' (nominal scale, FLAG_UNCALIBRATED), 'sim-truth' (the simulator's exact inverse), 'auto' (sim-truth for sim, otherwise required) (default auto)"},
    {"rate_hz", "sample rate, Hz, 1..1000 (default 100)"},
    {"lcm_url", "LCM URL (default $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)"},
    {"channel_prefix", "text before MOCAP/ in every channel (default none)"},
    {"auth_key_file", "the site key ([siphash|blake2b] 64 hex digits in a file of mode 0600): every message published carries a MAC, commands without a valid one are refused and counted (default none: off)"},
    {"publish_raw", "also publish marg_raw_sample_t on .../RAW (default false)"},
    {"record_raw", "also write every raw sample to this CSV file (replay / mocap-calibrate input) (default none)"},
    {"queue_size", "samples buffered between acquisition and publishing, 10..100000 (default 2000)"},
    {"duration", "stop after this many seconds, 0 = run until SIGINT/SIGTERM (default 0)"},
    {"health_period", "seconds between health messages (default 1)"},
    {"mag_auto_set_reset", "send a set/reset pulse when a polarity flip is detected (default true)"},
    {"serial.device", "serial device path (default /dev/ttyUSB0)"},
    {"serial.baud", "baud rate: 9600 19200 38400 57600 115200 230400 460800 921600 (default 115200)"},
    {"serial.reopen_max", "longest backoff between reopen attempts, s (default 2)"},
    {"replay.file", "raw CSV recording (t_us,gx,gy,gz,ax,ay,az,mx,my,mz,temp; gzip accepted)"},
    {"replay.fast", "replay as fast as possible instead of paced by the recorded time (default false)"},
    {"replay.loop", "start again at the end (default false; also for xsens)"},
    {"replay.start", "xio, xsens: when replay.device_origin plays: Unix time, s, or 'site' = $MOCAP_SITE_START (set by mocap-launch for all it starts: the devices of one recording play in step); a start in the past skips what is past (default 0 = as the daemon starts)"},
    {"replay.device_origin", "xio, xsens: the device time played at replay.start, s; earlier samples are skipped (default first: the recording's first sample)"},
    {"xsens.file", "source = xsens: an Xsens MT Manager text export of this sensor (any MT Manager version, tab/comma/semicolon/space); paced by its sample times unless replay.fast; factory calibrated (calibration auto = factory)"},
    {"xsens.mag_scale", "uT per unit of the export's normalised magnetometer (default 50)"},
    {"xio.folder", "source = xio: an x-IMU3 GUI recording folder of this device (Inertial.csv, Magnetometer.csv, Quaternion.csv, plain or .gz); the 20 Hz magnetometer interpolated to the inertial samples; paced by the device times unless replay.fast; factory calibrated"},
    {"xio.mag_scale", "uT per x-IMU3 magnetometer a.u. (default 50; also for source = ximu3)"},
    {"ximu3.transport", "source = ximu3 (a live x-IMU3's data messages, ASCII or binary): serial (serial.device, e.g. /dev/ttyACM0; reopened when pulled) | udp (ximu3.udp_port) | tcp (ximu3.tcp; reconnected) (default serial)"},
    {"ximu3.udp_port", "udp: the local port the x-IMU3 sends its data messages to, 1..65535"},
    {"ximu3.tcp", "tcp: HOST:PORT of the x-IMU3 (its TCP server, e.g. 192.168.1.1:7000)"},
    {"iio.device", "source = iio (a Linux IIO IMU: MPU-9250/ICM-20948, LSM9DS1, BMI160/BMI270, BNO055, ...): the device with in_accel_* and in_anglvel_* (default iio:device0)"},
    {"iio.magn_device", "the device with in_magn_* ('' = iio.device when it has them, else none) (default '')"},
    {"iio.sampling_frequency", "Hz written to each device's sampling_frequency (0 = leave it) (default 0)"},
    {"iio.trigger", "written to each device's trigger/current_trigger ('' = leave it) (default '')"},
    {"iio.root", "prefix of /sys/bus/iio/devices and /dev ('' = the machine's; tests: a tree in a temporary folder) (default '')"},
    {"sim.seed", "simulator seed: noise and the board's drawn errors (default 1)"},
    {"sim.motion", "static | tilt_table | calibration | bvh | wearer (a whole simulated wearer, sim.gait etc. below) (default bvh)"},
    {"sim.mount", "wearer: the sensor's orientation on its segment: random (drawn from sim.seed) | identity | 'w x y z' (default random)"},
    {"sim.bvh_file", "BVH clip (default the bundled CMU 09_01 run)"},
    {"sim.bvh_joint", "BVH joint to follow (default the CMU joint of the segment)"},
    {"sim.errors", "lowcost (a low-cost MEMS board, errors drawn from the seed) | ideal (default lowcost)"},
    {"sim.field_strength", "site field strength, uT (default 50)"},
    {"sim.field_dip", "site field dip, deg (default 65)"},
    {"sim.field_declination", "site declination, deg (default 3)"},
    {"sim.disturbance", "t0 t1 bx by bz: a world-fixed field (uT, NED) during [t0, t1) s; repeatable"},
};
}  // namespace

std::string Config::KeysHelp() {
  std::string s;
  for (const auto& k : kKeys) {
    std::string line = std::string("  ") + k.key;
    if (line.size() < 24) line += std::string(24 - line.size(), ' ');
    s += line + k.doc + "\n";
  }
  return s + simulation::WearerSimSpec::KeysHelp();
}

void Config::Set(const std::string& key, const std::string& v, const std::string& where) {
  const std::string w = where.empty() ? key : where + ": " + key;
  if (key == "sensor_id") sensor_id = v;
  else if (key == "wearer") wearer = v;
  else if (key == "segment") segment = v;
  else if (key == "source") source = v;
  else if (key == "calibration") calibration = v;
  else if (key == "rate_hz") rate_hz = ParseDouble(v, w);
  else if (key == "lcm_url") lcm_url = v;
  else if (key == "channel_prefix") channel_prefix = v;
  else if (key == "auth_key_file") auth_key_file = v;
  else if (key == "publish_raw") publish_raw = ParseBool(v, w);
  else if (key == "record_raw") record_raw = v;
  else if (key == "queue_size") queue_size = static_cast<int>(ParseLong(v, w));
  else if (key == "duration") duration = ParseDouble(v, w);
  else if (key == "health_period") health_period = ParseDouble(v, w);
  else if (key == "mag_auto_set_reset") mag_auto_set_reset = ParseBool(v, w);
  else if (key == "serial.device") serial_device = v;
  else if (key == "serial.baud") serial_baud = static_cast<int>(ParseLong(v, w));
  else if (key == "serial.reopen_max") serial_reopen_max = ParseDouble(v, w);
  else if (key == "replay.file") replay_file = v;
  else if (key == "replay.fast") replay_fast = ParseBool(v, w);
  else if (key == "replay.loop") replay_loop = ParseBool(v, w);
  else if (key == "replay.start") {
    if (v == "site") {
      const char* e = std::getenv("MOCAP_SITE_START");
      if (!e) throw std::invalid_argument(w + ": replay.start = site: $MOCAP_SITE_START is not set (mocap-launch sets it)");
      replay_start_utime = static_cast<int64_t>(ParseDouble(e, w + ": replay.start ($MOCAP_SITE_START)") * 1e6);
    } else {
      replay_start_utime = static_cast<int64_t>(ParseDouble(v, w) * 1e6);
    }
  } else if (key == "replay.device_origin") replay_device_origin = v == "first" ? NAN : ParseDouble(v, w);
  else if (key == "xsens.file") xsens_file = v;
  else if (key == "xsens.mag_scale") xsens_mag_scale = ParseDouble(v, w);
  else if (key == "xio.folder") xio_folder = v;
  else if (key == "xio.mag_scale") xio_mag_scale = ParseDouble(v, w);
  else if (key == "ximu3.transport") ximu3_transport = v;
  else if (key == "ximu3.udp_port") ximu3_udp_port = static_cast<int>(ParseLong(v, w));
  else if (key == "ximu3.tcp") ximu3_tcp = v;
  else if (key == "iio.root") iio_root = v;
  else if (key == "iio.device") iio_device = v;
  else if (key == "iio.magn_device") iio_magn_device = v;
  else if (key == "iio.sampling_frequency") iio_sampling_frequency = ParseDouble(v, w);
  else if (key == "iio.trigger") iio_trigger = v;
  else if (key == "sim.seed") sim_seed = static_cast<uint64_t>(ParseLong(v, w));
  else if (key == "sim.motion") sim_motion = v;
  else if (key == "sim.mount") sim_mount = v;
  else if (key.rfind("sim.", 0) == 0 && sim_wearer.Set(key.substr(4), v, w)) {
  }
  else if (key == "sim.bvh_file") sim_bvh_file = v;
  else if (key == "sim.bvh_joint") sim_bvh_joint = v;
  else if (key == "sim.errors") sim_errors = v;
  else if (key == "sim.field_strength") sim_field_strength = ParseDouble(v, w);
  else if (key == "sim.field_dip") sim_field_dip = ParseDouble(v, w);
  else if (key == "sim.field_declination") sim_field_declination = ParseDouble(v, w);
  else if (key == "sim.disturbance") {
    std::istringstream in(v);
    double n[5];
    for (double& x : n)
      if (!(in >> x)) throw std::invalid_argument(w + ": want 't0 t1 bx by bz', got '" + v + "'");
    sim_disturbances.push_back({n[0], n[1], {n[2], n[3], n[4]}, {}});
  } else {
    throw std::invalid_argument(w + ": unknown key (see --help)");
  }
}

namespace {
// sim.mount other than random: identity or 'w x y z' (normalised); nullopt when neither.
std::optional<Quat> ParseMount(const std::string& v) {
  if (v == "identity") return Quat::Identity();
  std::istringstream in(v);
  Quat q;
  std::string extra;
  if (!(in >> q.w >> q.x >> q.y >> q.z) || (in >> extra) || !(Norm(q) > 0.1)) return std::nullopt;
  return Normalized(q);
}
}  // namespace

void Config::Validate() const {
  auto bad = [](const std::string& key, const std::string& why) { throw std::invalid_argument(key + ": " + why); };
  if (!channels::IsValidWearerName(wearer)) bad("wearer", "'" + wearer + "' is not [A-Za-z0-9_-]{1,32}");
  if (!SegmentFromName(segment)) bad("segment", "unknown segment '" + segment + "'");
  if (!lcm_url.empty()) io::ValidateLcmUrl(lcm_url);
  if (source != "sim" && source != "serial" && source != "replay" && source != "xsens" && source != "xio" &&
      source != "ximu3" && source != "iio")
    bad("source", "'" + source + "' is not sim, serial, replay, xsens, xio, ximu3 or iio");
  if (!(iio_sampling_frequency >= 0 && iio_sampling_frequency <= 10000)) bad("iio.sampling_frequency", "must be in 0..10000 Hz");
  for (const auto& [k, d] : {std::pair<const char*, const std::string*>{"iio.device", &iio_device}, {"iio.magn_device", &iio_magn_device}})
    if (d->find('/') != std::string::npos || d->find("..") != std::string::npos) bad(k, "a device name such as iio:device0, got '" + *d + "'");
  if (ximu3_transport != "serial" && ximu3_transport != "udp" && ximu3_transport != "tcp")
    bad("ximu3.transport", "'" + ximu3_transport + "' is not serial, udp or tcp");
  if (source == "ximu3" && ximu3_transport == "udp" && !(ximu3_udp_port >= 1 && ximu3_udp_port <= 65535))
    bad("ximu3.udp_port", "required for ximu3.transport = udp, 1..65535");
  if (source == "ximu3" && ximu3_transport == "tcp") {
    const size_t colon = ximu3_tcp.rfind(':');
    long port = 0;
    if (colon == std::string::npos || colon == 0 || !ParseInteger(std::string_view(ximu3_tcp).substr(colon + 1), &port) ||
        port < 1 || port > 65535)
      bad("ximu3.tcp", "want HOST:PORT, got '" + ximu3_tcp + "'");
  }
  if (source == "xio" && xio_folder.empty()) bad("xio.folder", "required for source = xio");
  if (!(xio_mag_scale > 0 && xio_mag_scale <= 10000)) bad("xio.mag_scale", "must be in (0, 10000] uT");
  if (source == "xsens" && xsens_file.empty()) bad("xsens.file", "required for source = xsens");
  if (replay_start_utime < 0 || replay_start_utime > (int64_t{1} << 53)) bad("replay.start", "must be a Unix time in s");
  if (std::isfinite(replay_device_origin) ? replay_device_origin < 0 || replay_device_origin > 1e12 : !std::isnan(replay_device_origin))
    bad("replay.device_origin", "must be a device time >= 0 s");
  if ((source == "xsens" || source == "xio" || source == "ximu3") && (publish_raw || !record_raw.empty()))
    bad(publish_raw ? "publish_raw" : "record_raw", "source = xsens delivers calibrated samples, no raw counts");
  if (!(xsens_mag_scale > 0 && xsens_mag_scale <= 10000)) bad("xsens.mag_scale", "must be in (0, 10000] uT");
  if (!(rate_hz >= 1 && rate_hz <= 1000)) bad("rate_hz", "must be in 1..1000");
  if (queue_size < 10 || queue_size > 100000) bad("queue_size", "must be in 10..100000");
  if (!(duration >= 0)) bad("duration", "must be >= 0");
  if (!(health_period > 0)) bad("health_period", "must be > 0");
  if (source == "replay" && replay_file.empty()) bad("replay.file", "required for source = replay");
  if (source != "sim" && calibration == "sim-truth") bad("calibration", "sim-truth needs source = sim");
  if (sim_motion != "static" && sim_motion != "tilt_table" && sim_motion != "calibration" && sim_motion != "bvh" &&
      sim_motion != "wearer")
    bad("sim.motion", "'" + sim_motion + "' is not static, tilt_table, calibration, bvh or wearer");
  sim_wearer.Validate();
  if (sim_mount != "random" && !ParseMount(sim_mount))
    bad("sim.mount", "'" + sim_mount + "' is not random, identity or 'w x y z'");
  if (sim_errors != "lowcost" && sim_errors != "ideal") bad("sim.errors", "'" + sim_errors + "' is not lowcost or ideal");
  if (!(serial_reopen_max > 0)) bad("serial.reopen_max", "must be > 0");
  if (!io::IsSupportedBaud(serial_baud) || serial_baud < 9600) bad("serial.baud", std::to_string(serial_baud) + " is not a supported rate");
}

std::string Config::Dump() const {
  std::ostringstream o;
  o << "# mocap-sensord effective configuration\n";
  o << "sensor_id = " << sensor_id << "\nwearer = " << wearer << "\nsegment = " << segment << "\nsource = " << source
    << "\ncalibration = " << calibration << "\nrate_hz = " << rate_hz << "\nlcm_url = " << lcm_url
    << "\nchannel_prefix = " << channel_prefix << "\nauth_key_file = " << auth_key_file << "\npublish_raw = " << (publish_raw ? "true" : "false")
    << "\nrecord_raw = " << record_raw << "\nqueue_size = " << queue_size << "\nduration = " << duration << "\nhealth_period = " << health_period
    << "\nmag_auto_set_reset = " << (mag_auto_set_reset ? "true" : "false") << "\nserial.device = " << serial_device
    << "\nserial.baud = " << serial_baud << "\nserial.reopen_max = " << serial_reopen_max
    << "\nreplay.file = " << replay_file << "\nreplay.fast = " << (replay_fast ? "true" : "false")
    << "\nreplay.loop = " << (replay_loop ? "true" : "false") << "\nreplay.start = " << std::fixed
    << std::setprecision(6) << 1e-6 * static_cast<double>(replay_start_utime) << std::defaultfloat
    << "\nreplay.device_origin = " << (std::isfinite(replay_device_origin) ? std::to_string(replay_device_origin) : std::string("first"))
    << "\nxsens.file = " << xsens_file
    << "\nxsens.mag_scale = " << xsens_mag_scale << "\nxio.folder = " << xio_folder
    << "\nxio.mag_scale = " << xio_mag_scale << "\nximu3.transport = " << ximu3_transport
    << "\nximu3.udp_port = " << ximu3_udp_port << "\nximu3.tcp = " << ximu3_tcp << "\niio.root = " << iio_root
    << "\niio.device = " << iio_device << "\niio.magn_device = " << iio_magn_device
    << "\niio.sampling_frequency = " << iio_sampling_frequency << "\niio.trigger = " << iio_trigger
    << "\nsim.seed = " << sim_seed
    << "\nsim.motion = " << sim_motion << "\nsim.bvh_file = " << sim_bvh_file << "\nsim.bvh_joint = " << sim_bvh_joint
    << "\nsim.errors = " << sim_errors << "\nsim.field_strength = " << sim_field_strength
    << "\nsim.field_dip = " << sim_field_dip << "\nsim.field_declination = " << sim_field_declination
    << "\nsim.mount = " << sim_mount << "\n" << sim_wearer.Dump();
  for (const auto& d : sim_disturbances)
    o << "sim.disturbance = " << d.t0 << " " << d.t1 << " " << d.field_W.x << " " << d.field_W.y << " "
      << d.field_W.z << "\n";
  return o.str();
}

void LoadConfigText(Config* cfg, const std::string& text, const std::string& source) {
  for (const auto& kv : ParseKeyValues(text, source)) cfg->Set(kv.key, kv.value, kv.where);
}

// ---------------------------------------------------------------------------------------------
// Simulated source: paced in real time on absolute deadlines.

namespace {

sensor::ErrorModel SimErrors(const Config& c) {
  return c.sim_errors == "ideal" ? sensor::ErrorModel::Ideal() : sensor::ErrorModel::LowCostMems(c.sim_seed);
}

}  // namespace

simulation::SimulatedWearer MakeSimulatedWearer(const Config& c) {
  const sensor::BvhClip clip = sensor::ParseBvh(io::ReadFile(c.sim_wearer.ClipFile(DataDir())));
  return simulation::SimulatedWearer(clip, c.sim_wearer.script, c.sim_wearer.CycleMin(), c.sim_wearer.CycleMax());
}

SimSampler::SimSampler(const Config& c, const simulation::SimulatedWearer* shared) {
  if (c.sim_motion == "static") {
    motion_ = std::make_unique<sensor::StaticMotion>(FromEulerZYX({0.3, 0.05, -0.02}));
  } else if (c.sim_motion == "tilt_table") {
    motion_ = std::make_unique<sensor::ScriptedMotion>(sensor::ScriptedMotion::TiltTable(Quat::Identity()));
  } else if (c.sim_motion == "calibration") {
    motion_ = std::make_unique<sensor::SegmentedMotion>(sensor::SegmentedMotion::CalibrationSession());
  } else if (c.sim_motion == "wearer") {
    std::optional<simulation::SimulatedWearer> own;
    if (!shared) own.emplace(MakeSimulatedWearer(c));
    const simulation::SimulatedWearer& wearer = shared ? *shared : *own;
    Quat mount;
    if (c.sim_mount == "random") {
      std::mt19937_64 rng(c.sim_seed * 31 + 7);
      std::normal_distribution<double> n01(0, 1);
      mount = Normalized(Quat{n01(rng), n01(rng), n01(rng), n01(rng)});
    } else {
      mount = *ParseMount(c.sim_mount);  // validated
    }
    motion_ = wearer.SensorMotion(*SegmentFromName(c.segment), mount);
  } else {
    const std::string file = c.sim_bvh_file.empty() ? DataDir() + "/bvh/09_01.bvh" : c.sim_bvh_file;
    clip_ = sensor::ParseBvh(io::ReadFile(file));
    const std::string joint =
        c.sim_bvh_joint.empty() ? sensor::CmuJointForSegment(*SegmentFromName(c.segment)) : c.sim_bvh_joint;
    const int j = clip_.Find(joint);
    if (j < 0) throw std::invalid_argument("sim.bvh_joint: no joint '" + joint + "' in " + file);
    motion_ = std::make_unique<sensor::BvhMotion>(clip_, j, Vec3{0, 0, 0});
  }
  sensor::SimulatorConfig sc;
  sc.errors = SimErrors(c);
  sc.seed = c.sim_seed * 7919 + 17;
  sc.site = {c.sim_field_strength, c.sim_field_dip, c.sim_field_declination};
  sc.disturbances = c.sim_disturbances;
  sim_ = std::make_unique<sensor::MargSimulator>(*motion_, sc);
  rate_ = c.rate_hz;
  // Real boards are not synchronised, and aligned instants would make every sensor of a site send
  // in one burst (receivers with short queues, like lcm-logger's, drop from such bursts).
  phase_ = static_cast<double>((c.sim_seed * 2654435761ULL) % 1000ULL) / 1000.0;
}

SimSampler::~SimSampler() = default;

sensor::RawSample SimSampler::Sample(double t) { return sim_->Sample(t, rate_); }
void SimSampler::SetReset() { sim_->SetReset(); }

namespace {

class SimSource final : public Source {
 public:
  explicit SimSource(const Config& c) : sampler_(c), rate_(c.rate_hz) {
    start_mono_ = MonotonicUs();
    epoch_ = c.sim_wearer.epoch_utime;
    if (epoch_ > 0) {
      // On the shared clock: sample n is at epoch + (n + phase) / rate (none before the epoch), so
      // the sensors of a wearer sample the same motion, each at its own phase.
      phase_ = sampler_.phase();
      const double since = (NowUtime() - epoch_) * 1e-6;
      n_ = std::max(0L, static_cast<long>(std::floor(since * rate_ - phase_)) + 1);
    }
  }
  bool Read(Acquired* out, bool* eof) override {
    *eof = false;
    // With an epoch: on the shared (realtime) clock, stamped with the sample's own instant;
    // without: paced on the monotonic clock from the daemon's start, stamped when acquired.
    const bool shared = epoch_ > 0;
    const int64_t due = shared ? epoch_ + static_cast<int64_t>(std::llround((n_ + phase_) * 1e6 / rate_))
                               : start_mono_ + static_cast<int64_t>(std::llround(n_ * 1e6 / rate_));
    timespec ts{static_cast<time_t>(due / 1000000), static_cast<long>((due % 1000000) * 1000)};
    while (clock_nanosleep(shared ? CLOCK_REALTIME : CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    out->utime = shared ? due : NowUtime();
    out->raw = sampler_.Sample(shared ? (due - epoch_) * 1e-6 : n_ / rate_);
    out->gap_before = false;
    ++n_;
    return true;
  }
  void SetReset() override { sampler_.SetReset(); }
  std::string Describe() const override { return "sim"; }

 private:
  SimSampler sampler_;
  double rate_;
  int64_t start_mono_;
  int64_t epoch_ = 0;
  double phase_ = 0;
  long n_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Serial source: termios raw mode, line protocol, reopen with backoff.

class SerialSource final : public Source {
 public:
  SerialSource(const Config& c, Counters* counters)
      : path_(c.serial_device), baud_(c.serial_baud), reopen_max_(c.serial_reopen_max), rate_(c.rate_hz),
        counters_(counters) {
    if (!Open()) {
      // Not fatal: a device that is not plugged in yet is reopened with backoff.
      gap_start_ = NowUtime();
      reopening_ = true;
    }
  }
  ~SerialSource() override {
    if (fd_ >= 0) close(fd_);
  }
  bool reopening() const override { return reopening_; }
  std::string Describe() const override { return "serial:" + path_; }

  void SetReset() override {
    if (fd_ < 0) return;
    const std::string cmd = sensor::FormatCommand("SR");
    if (write(fd_, cmd.data(), cmd.size()) < 0) counters_->Error("serial write: " + std::string(std::strerror(errno)));
  }

  bool Read(Acquired* out, bool* eof) override {
    *eof = false;
    if (fd_ < 0) {
      const int64_t now = MonotonicUs();
      if (now < next_try_) {
        usleep(static_cast<useconds_t>(std::min<int64_t>(next_try_ - now, 100000)));
        return false;
      }
      if (!Open()) {
        backoff_ = std::min(backoff_ * 2, reopen_max_);
        next_try_ = MonotonicUs() + static_cast<int64_t>(backoff_ * 1e6);
        return false;
      }
      counters_->reopens++;
      counters_->last_gap_us = NowUtime() - gap_start_;
      gap_pending_ = true;
      reopening_ = false;
      backoff_ = 0.1;
    }
    std::string line, why;
    while (true) {
      const io::SerialLines::Status st = lines_.Next(fd_, &line, &why);
      if (st == io::SerialLines::Status::kNothing) return false;
      if (st == io::SerialLines::Status::kLost) {
        Lost(why);
        return false;
      }
      if (st == io::SerialLines::Status::kOverlong) {  // garbage without line ends
        counters_->malformed++;
        counters_->Error("malformed input: no line end");
        continue;
      }
      if (line.empty()) continue;
      sensor::RawSample s;
      const sensor::LineError e = sensor::ParseMargLine(line, &s);
      if (e != sensor::LineError::kOk) {
        counters_->malformed++;
        counters_->Error(std::string("malformed line: ") + sensor::LineErrorName(e));
        continue;
      }
      out->raw = s;
      out->utime = NowUtime();
      // Device-time gap: samples lost on the wire.
      if (last_device_us_ >= 0) {
        const double dt = 1e-6 * static_cast<double>(s.device_time_us - last_device_us_);
        const long missing = std::lround(dt * rate_) - 1;
        if (missing > 0 && missing < 100000) counters_->dropped += missing;
      }
      last_device_us_ = s.device_time_us;
      out->gap_before = gap_pending_;
      gap_pending_ = false;
      return true;
    }
  }

 private:
  bool Open() {
    std::string error;
    const int fd = io::OpenRawSerial(path_, baud_, &error);
    if (fd < 0) {
      counters_->Error(error);
      return false;
    }
    fd_ = fd;
    lines_.Clear();
    return true;
  }
  void Lost(const std::string& why) {
    counters_->Error("serial " + path_ + ": " + why + "; reopening");
    close(fd_);
    fd_ = -1;
    reopening_ = true;
    gap_start_ = NowUtime();
    backoff_ = 0.1;
    next_try_ = MonotonicUs() + 100000;
  }

  std::string path_;
  int baud_;
  double reopen_max_, rate_;
  Counters* counters_;
  int fd_ = -1;
  io::SerialLines lines_{4 * sensor::kMaxLineLength};
  bool reopening_ = false, gap_pending_ = false;
  int64_t gap_start_ = 0, next_try_ = 0, last_device_us_ = -1;
  double backoff_ = 0.1;
};

// ---------------------------------------------------------------------------------------------
// Replay source: a raw CSV, paced by the recorded device time or as fast as possible.

class ReplaySource final : public Source {
 public:
  ReplaySource(const Config& c, Counters* counters)
      : file_(c.replay_file), fast_(c.replay_fast), loop_(c.replay_loop), counters_(counters) {
    Start();
  }
  std::string Describe() const override { return "replay:" + file_; }
  bool has_magnetometer() const override { return has_mag_; }
  bool Read(Acquired* out, bool* eof) override {
    *eof = false;
    std::string line, err;
    while (true) {
      if (!reader_->Next(&line)) {
        if (!loop_) {
          *eof = true;
          return false;
        }
        Start();
        continue;
      }
      if (line.empty()) continue;
      sensor::RawSample s;
      if (!sensor::ParseRawCsvLine(line, &s, &err)) {
        counters_->malformed++;
        counters_->Error(file_ + ":" + std::to_string(reader_->line_number()) + ": " + err);
        continue;
      }
      has_mag_ = !(s.flags & sensor::kRawMagAbsent);
      if (!fast_) {
        if (t0_device_ < 0) {
          t0_device_ = s.device_time_us;
          t0_mono_ = MonotonicUs();
        }
        const int64_t due = t0_mono_ + (s.device_time_us - t0_device_);
        timespec ts{static_cast<time_t>(due / 1000000), static_cast<long>((due % 1000000) * 1000)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
        }
      }
      out->raw = s;
      out->utime = NowUtime();
      out->gap_before = false;
      return true;
    }
  }

 private:
  void Start() {
    reader_ = std::make_unique<io::LineReader>(file_);
    std::string header;
    if (!reader_->Next(&header) || header.rfind("t_us,", 0) != 0)
      throw std::runtime_error(file_ + ":1: expected the header " + std::string(sensor::kRawCsvHeader));
    t0_device_ = -1;
  }
  std::string file_;
  bool fast_, loop_;
  Counters* counters_;
  std::unique_ptr<io::LineReader> reader_;
  int64_t t0_device_ = -1, t0_mono_ = 0;
  bool has_mag_ = true;
};

}  // namespace

std::unique_ptr<Source> MakeSimSource(const Config& cfg, sensor::CountScale* lsb) {
  *lsb = SimErrors(cfg).lsb;
  return std::make_unique<SimSource>(cfg);
}
std::unique_ptr<Source> MakeSerialSource(const Config& cfg, Counters* c) { return std::make_unique<SerialSource>(cfg, c); }
std::unique_ptr<Source> MakeReplaySource(const Config& cfg, Counters* c) { return std::make_unique<ReplaySource>(cfg, c); }

// A recording of a factory-calibrated device (an Xsens export, an x-IMU3 GUI folder), parsed whole
// at start (a trial's file is a few MB) into SI samples, then handed out paced by its device
// times (or as fast as possible, or looped).
namespace {
class RecordedSiSource final : public Source {
 public:
  RecordedSiSource(RecordedDevice rec, const Config& c)
      : rec_(std::move(rec)), fast_(c.replay_fast), loop_(c.replay_loop), start_utime_(c.replay_start_utime),
        device_origin_s_(c.replay_device_origin) {}
  std::string Describe() const override { return rec_.describe; }
  bool has_magnetometer() const override { return rec_.has_mag; }
  bool Read(Acquired* out, bool* eof) override {
    *eof = false;
    if (next_ >= rec_.samples.size()) {
      if (!loop_) {
        *eof = true;
        return false;
      }
      next_ = 0;
      t0_device_ = -1;
      start_utime_ = 0;  // a loop plays on at once
    }
    if (!fast_ && t0_device_ < 0) {
      // Device time t0_device_ plays at monotonic t0_mono_: the configured start (replay.start,
      // replay.device_origin), else the first sample now.
      const bool origin = std::isfinite(device_origin_s_);
      t0_device_ = origin ? static_cast<int64_t>(device_origin_s_ * 1e6) : rec_.samples[next_].t_us;
      const int64_t now_real = NowUtime();
      t0_real_ = start_utime_ > 0 ? start_utime_ : now_real;
      t0_mono_ = MonotonicUs() + (t0_real_ - now_real);
    }
    if (fast_ && t0_device_ < 0 && std::isfinite(device_origin_s_)) t0_device_ = static_cast<int64_t>(device_origin_s_ * 1e6);
    // Before the origin, or already past (a start in the past, a restarted daemon): skipped, and
    // the next sample played marks the gap.
    bool skipped = false;
    while (next_ < rec_.samples.size() &&
           (rec_.samples[next_].t_us < t0_device_ ||
            (!fast_ && t0_mono_ + (rec_.samples[next_].t_us - t0_device_) < MonotonicUs() - 100000))) {
      ++next_;
      skipped = true;
    }
    if (skipped) gap_ = true;
    if (next_ >= rec_.samples.size()) return false;
    const RecordedSample& s = rec_.samples[next_];
    if (!fast_) {
      const int64_t due = t0_mono_ + (s.t_us - t0_device_);
      if (due - MonotonicUs() > 100000) {  // at most ~100 ms per call (the caller's contract)
        timespec ts{0, 100000000};
        nanosleep(&ts, nullptr);
        return false;
      }
      timespec ts{static_cast<time_t>(due / 1000000), static_cast<long>((due % 1000000) * 1000)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
    }
    *out = ToAcquired(s);
    // Paced: the sample's time is when it was due, on the host clock (the recording's own timing,
    // whatever the scheduler did); as fast as possible: when it was read.
    out->utime = fast_ ? NowUtime() : t0_real_ + (s.t_us - t0_device_);
    out->gap_before = out->gap_before || gap_;
    gap_ = false;
    ++next_;
    return true;
  }

 private:
  RecordedDevice rec_;
  bool fast_, loop_;
  int64_t start_utime_;
  double device_origin_s_;
  size_t next_ = 0;
  int64_t t0_device_ = -1, t0_mono_ = 0, t0_real_ = 0;
  bool gap_ = false;
};
}  // namespace

Acquired ToAcquired(const RecordedSample& s) {
  Acquired a;
  a.si = true;
  a.gyro_si = s.gyro;
  a.accel_si = s.accel;
  a.mag_si = s.mag;
  a.raw.device_time_us = s.t_us;
  a.raw.flags = IsFinite(s.mag) ? 0u : static_cast<uint32_t>(sensor::kRawMagAbsent);
  a.gap_before = s.gap_before;
  return a;
}

namespace {
double MedianRate(const std::vector<RecordedSample>& v) {
  std::vector<int64_t> d;
  for (size_t i = 1; i < v.size(); ++i) d.push_back(v[i].t_us - v[i - 1].t_us);
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  const int64_t m = d[d.size() / 2];
  return m > 0 ? 1e6 / static_cast<double>(m) : 0;
}
}  // namespace

// An Xsens export: malformed rows and lost packets counted; a lost packet marks the next
// sample's gap. The device's orientation (sensor to its earth frame, ENU unless the header says
// otherwise) turned into NED.
RecordedDevice LoadXsensRecording(const Config& cfg, Counters* c) {
  const sensor::XsensExport x = sensor::ParseXsensExport(io::ReadFile(cfg.xsens_file), cfg.xsens_file);
  if (x.samples.empty()) throw std::runtime_error("xsens.file: " + cfg.xsens_file + " has no valid sample");
  c->malformed += x.rows_malformed;
  c->dropped += x.packets_lost;
  if (x.rows_malformed) c->Error(cfg.xsens_file + ": " + std::to_string(x.rows_malformed) + " malformed rows skipped");
  // q_NED<-F for the export's earth frame F.
  const double h = std::sqrt(0.5);
  Quat q_ned_f{1, 0, 0, 0};
  if (x.frame == "ENU") q_ned_f = {0, h, h, 0};
  else if (x.frame == "NWU") q_ned_f = {0, 1, 0, 0};
  RecordedDevice r;
  r.describe = "xsens:" + cfg.xsens_file + " (" + x.device_id + ")";
  r.has_mag = x.has_mag;
  r.device_id = x.device_id;
  for (size_t i = 0; i < x.samples.size(); ++i) {
    const auto& s = x.samples[i];
    RecordedSample o{s.t_us, s.gyro, s.accel, s.mag * cfg.xsens_mag_scale,
                     i > 0 && s.packet > x.samples[i - 1].packet + 1, std::nullopt};
    if (s.q_es && IsFinite(*s.q_es)) o.q_device_ned = Normalized(q_ned_f * *s.q_es);
    r.samples.push_back(o);
  }
  r.rate_hz = x.rate_hz > 0 ? x.rate_hz : MedianRate(r.samples);
  return r;
}

// An x-IMU3 GUI folder (plain or .gz files); a gap in the device's stream marks the next sample.
// The on-board AHRS (sensor to NWU) turned into NED.
RecordedDevice LoadXioRecording(const Config& cfg, Counters* c) {
  const std::string& folder = cfg.xio_folder;
  auto read = [&](const char* name, bool required) {
    for (const std::string ext : {".csv", ".csv.gz"}) {
      try {
        return io::ReadFile(folder + "/" + name + ext);
      } catch (const std::exception&) {
      }
    }
    if (required) throw std::runtime_error("xio.folder: " + folder + " has no " + name + ".csv");
    return std::string();
  };
  const sensor::XioRecording x =
      sensor::ParseXioRecording(read("Inertial", true), read("Magnetometer", false), read("Quaternion", false), folder);
  if (x.samples.empty()) throw std::runtime_error("xio.folder: " + folder + " has no valid sample");
  c->malformed += x.rows_malformed;
  RecordedDevice r;
  r.describe = "xio:" + folder;
  r.has_mag = x.mag_samples > 0;
  r.rate_hz = x.inertial_rate_hz;
  const Quat q_ned_nwu{0, 1, 0, 0};
  for (size_t i = 0; i < x.samples.size(); ++i) {
    const auto& s = x.samples[i];
    const bool gap = i > 0 && x.inertial_rate_hz > 0 &&
                     static_cast<double>(s.t_us - x.samples[i - 1].t_us) > 1.5e6 / x.inertial_rate_hz;
    RecordedSample o{s.t_us, s.gyro, s.accel, s.mag * cfg.xio_mag_scale, gap, std::nullopt};
    if (s.q_ahrs && IsFinite(*s.q_ahrs)) o.q_device_ned = Normalized(q_ned_nwu * *s.q_ahrs);
    r.samples.push_back(o);
  }
  return r;
}

std::unique_ptr<Source> MakeXsensSource(const Config& cfg, Counters* c) {
  return std::make_unique<RecordedSiSource>(LoadXsensRecording(cfg, c), cfg);
}
std::unique_ptr<Source> MakeXioSource(const Config& cfg, Counters* c) {
  return std::make_unique<RecordedSiSource>(LoadXioRecording(cfg, c), cfg);
}

// A live x-IMU3: bytes from USB serial, UDP or TCP into the decoder; the device's timestamps mapped
// to host time (DeviceClock), the magnetometer's own, slower stream resampled to the inertial
// samples (MagResampler, live: a sample waits at most 60 ms for the next field). Reopened or
// reconnected with backoff when the device goes away (serial, tcp).
class Ximu3Source final : public Source {
 public:
  Ximu3Source(const Config& c, Counters* counters)
      : transport_(c.ximu3_transport), device_(c.serial_device), baud_(c.serial_baud), udp_port_(c.ximu3_udp_port),
        tcp_(c.ximu3_tcp), reopen_max_(c.serial_reopen_max), scale_(c.xio_mag_scale), counters_(counters) {
    if (!Open()) reopening_ = true;  // not fatal: reopened with backoff
  }
  ~Ximu3Source() override {
    if (fd_ >= 0) close(fd_);
  }
  std::string Describe() const override {
    return "ximu3:" + transport_ + ":" + (transport_ == "serial" ? device_ : transport_ == "udp" ? std::to_string(udp_port_) : tcp_);
  }
  bool reopening() const override { return reopening_; }
  bool Read(Acquired* out, bool* eof) override {
    *eof = false;
    while (ready_.empty()) {
      if (fd_ < 0) {
        const int64_t now = MonotonicUs();
        if (now < next_try_) {
          usleep(static_cast<useconds_t>(std::min<int64_t>(next_try_ - now, 100000)));
          return false;
        }
        if (!Open()) {
          backoff_ = std::min(backoff_ * 2, reopen_max_);
          next_try_ = MonotonicUs() + static_cast<int64_t>(backoff_ * 1e6);
          return false;
        }
        counters_->reopens++;
        reopening_ = false;
        backoff_ = 0.1;
        gap_pending_ = true;
      }
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, 100);
      if (r <= 0) {
        // Quiet: what waited for a field that did not come is completed (or gets none).
        if (newest_device_ >= 0) Complete(res_.Take(newest_device_ + 200000));
        return false;
      }
      uint8_t buf[4096];
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0) {
        if (n < 0 && (errno == EAGAIN || errno == EINTR)) return false;
        Lost(n == 0 ? "closed by the device" : std::strerror(errno));
        return false;
      }
      const int64_t host = NowUtime();
      const int64_t bad_before = dec_.counters().malformed;
      for (const auto& m : dec_.Feed(buf, static_cast<size_t>(n))) {
        if (m.kind == sensor::Ximu3Message::kInertial) {
          clock_.Update(m.t_us, host);
          if (newest_device_ >= 0 && dt_avg_ > 0 && m.t_us - newest_device_ > 1.5 * dt_avg_) {
            const long missing = std::lround(static_cast<double>(m.t_us - newest_device_) / dt_avg_) - 1;
            if (missing > 0 && missing < 100000) counters_->dropped += missing;
            gap_pending_ = true;
          }
          if (newest_device_ >= 0 && m.t_us > newest_device_) {
            const double dt = static_cast<double>(m.t_us - newest_device_);
            dt_avg_ = dt_avg_ > 0 ? 0.95 * dt_avg_ + 0.05 * std::min(dt, 3 * dt_avg_) : dt;
          }
          if (m.t_us <= newest_device_) {  // a time that went back (a device reset): a new stream
            res_ = sensor::MagResampler{};
            dt_avg_ = 0;
          }
          newest_device_ = m.t_us;
          res_.AddInertial(m.t_us, m.a * (M_PI / 180.0), m.b * 9.80665);
          gaps_.push_back(gap_pending_);
          gap_pending_ = false;
        } else if (m.kind == sensor::Ximu3Message::kMagnetometer) {
          res_.AddMag(m.t_us, m.a * scale_);
        }
      }
      const int64_t bad = dec_.counters().malformed - bad_before;
      if (bad > 0) {
        counters_->malformed += bad;
        counters_->Error("x-IMU3: " + std::to_string(dec_.counters().malformed) + " malformed messages so far");
      }
      if (newest_device_ >= 0) Complete(res_.Take(newest_device_));
    }
    *out = ready_.front();
    ready_.pop_front();
    return true;
  }
  // A stream's magnetometer messages may start late: the field is there until shown otherwise.
  bool has_magnetometer() const override { return true; }

 private:
  void Complete(const std::vector<sensor::MagResampler::Out>& done) {
    for (const auto& o : done) {
      Acquired a = ToAcquired({o.t_us, o.gyro, o.accel, o.mag, false, std::nullopt});
      // Host time from the device's clock; never before the previous sample's (the estimate
      // moves as its window fills).
      a.utime = std::max(clock_.ToHost(o.t_us), last_utime_ + 1);
      last_utime_ = a.utime;
      a.gap_before = !gaps_.empty() && gaps_.front();
      if (!gaps_.empty()) gaps_.pop_front();
      ready_.push_back(a);
    }
    while (ready_.size() > 100000) ready_.pop_front();  // bounded (the caller drains it)
  }
  bool Open() {
    std::string error;
    int fd = -1;
    if (transport_ == "serial") {
      fd = io::OpenRawSerial(device_, baud_, &error);
    } else if (transport_ == "udp") {
      fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(static_cast<uint16_t>(udp_port_));
      a.sin_addr.s_addr = htonl(INADDR_ANY);
      if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        error = "udp port " + std::to_string(udp_port_) + ": " + std::strerror(errno);
        if (fd >= 0) close(fd);
        fd = -1;
      }
    } else {
      const size_t colon = tcp_.rfind(':');
      addrinfo hints{}, *res = nullptr;
      hints.ai_family = AF_INET;
      hints.ai_socktype = SOCK_STREAM;
      const int g = getaddrinfo(tcp_.substr(0, colon).c_str(), tcp_.substr(colon + 1).c_str(), &hints, &res);
      if (g != 0) {
        error = "tcp " + tcp_ + ": " + gai_strerror(g);
      } else {
        fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (fd < 0 || connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
          error = "tcp " + tcp_ + ": " + std::strerror(errno);
          if (fd >= 0) close(fd);
          fd = -1;
        }
        freeaddrinfo(res);
      }
    }
    if (fd < 0) {
      counters_->Error(error);
      return false;
    }
    fd_ = fd;
    dec_ = sensor::Ximu3Decoder{};
    return true;
  }
  void Lost(const std::string& why) {
    counters_->Error("x-IMU3 " + Describe() + ": " + why + "; reopening");
    if (newest_device_ >= 0) Complete(res_.Take(newest_device_, true));  // what was waiting for a field
    close(fd_);
    fd_ = -1;
    reopening_ = true;
    backoff_ = 0.1;
    next_try_ = MonotonicUs() + 100000;
  }
  std::string transport_, device_;
  int baud_, udp_port_;
  std::string tcp_;
  double reopen_max_, scale_;
  Counters* counters_;
  int fd_ = -1;
  bool reopening_ = false, gap_pending_ = false;
  double backoff_ = 0.1, dt_avg_ = 0;
  int64_t next_try_ = 0, newest_device_ = -1, last_utime_ = 0;
  sensor::Ximu3Decoder dec_;
  sensor::DeviceClock clock_;
  sensor::MagResampler res_;
  std::deque<bool> gaps_;
  std::deque<Acquired> ready_;
};

std::unique_ptr<Source> MakeXimu3Source(const Config& cfg, Counters* c) { return std::make_unique<Ximu3Source>(cfg, c); }

// ---------------------------------------------------------------------------------------------
// Linux IIO: the driver's buffered capture. Each device's scan elements are enabled (accel x,y,z
// and anglvel x,y,z, or magn x,y,z, and the timestamp), the buffer switched on, and its character
// device read scan by scan; raw counts out, the driver's scales as the nominal calibration.

namespace {

std::string ReadSysfs(const std::string& path) {
  std::string v = io::ReadFile(path);
  while (!v.empty() && (v.back() == '\n' || v.back() == ' ')) v.pop_back();
  return v;
}

void WriteSysfs(const std::string& path, const std::string& value, Counters* counters) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f || std::fputs(value.c_str(), f) < 0 || std::fclose(f) != 0) {
    if (f) std::fclose(f);
    counters->Error("iio: cannot write " + path + ": " + std::strerror(errno));
  }
}

struct IioDevice {
  std::string sys, dev;  // its sysfs folder and character device
  std::vector<sensor::IioChannel> channels;
  size_t scan_bytes = 0;
  int axis[3] = {-1, -1, -1};  // channel numbers of x, y, z
  int timestamp = -1;
  double scale = 1;            // of the axes (the driver's, in its unit)
  int fd = -1;
  std::string buf;
};

// Enables x, y, z of every kind (accel, anglvel, magn) and the timestamp; reads every enabled
// channel's index, type, scale and offset; axis[] are the first kind's.
IioDevice SetUpIio(const Config& c, const std::string& name, const std::vector<std::string>& kinds, Counters* counters) {
  const std::string& kind = kinds.front();
  IioDevice d;
  d.sys = c.iio_root + "/sys/bus/iio/devices/" + name;
  d.dev = c.iio_root + "/dev/" + name;
  const std::string se = d.sys + "/scan_elements/";
  const std::string key = kind == "magn" ? "iio.magn_device" : "iio.device";
  if (access((se + "in_" + kind + "_x_en").c_str(), F_OK) != 0)
    throw std::runtime_error(key + ": " + d.sys + " has no scan element in_" + kind + "_x (" + std::strerror(errno) + ")");
  if (c.iio_sampling_frequency > 0) WriteSysfs(d.sys + "/sampling_frequency", csv::FormatDouble(c.iio_sampling_frequency), counters);
  if (!c.iio_trigger.empty()) WriteSysfs(d.sys + "/trigger/current_trigger", c.iio_trigger, counters);
  WriteSysfs(d.sys + "/buffer/enable", "0", counters);
  const std::vector<std::string> want = {"in_" + kind + "_x", "in_" + kind + "_y", "in_" + kind + "_z"};
  for (const auto& k : kinds)
    for (const char* axis : {"_x", "_y", "_z"})
      if (access((se + "in_" + k + axis + "_en").c_str(), F_OK) == 0) WriteSysfs(se + "in_" + k + axis + "_en", "1", counters);
  if (access((se + "in_timestamp_en").c_str(), F_OK) == 0) WriteSysfs(se + "in_timestamp_en", "1", counters);
  // Every enabled channel is in the scan, ours or not.
  DIR* dir = opendir(se.c_str());
  if (!dir) throw std::runtime_error(key + ": " + se + ": " + std::strerror(errno));
  std::vector<std::string> enabled;
  while (dirent* e = readdir(dir)) {
    const std::string n = e->d_name;
    if (n.size() > 3 && n.compare(n.size() - 3, 3, "_en") == 0 && ReadSysfs(se + n) == "1") enabled.push_back(n.substr(0, n.size() - 3));
  }
  closedir(dir);
  for (const auto& n : enabled) {
    sensor::IioChannel ch;
    ch.name = n;
    const std::string type = ReadSysfs(se + n + "_type");
    if (!sensor::ParseIioType(type, &ch.type)) throw std::runtime_error(key + ": " + se + n + "_type: '" + type + "' is not a scan type");
    ch.index = static_cast<int>(ParseLong(ReadSysfs(se + n + "_index"), se + n + "_index"));
    // <name>_scale, else the type's shared one (in_accel_scale); the same for _offset.
    const std::string type_name = n.substr(0, n.rfind('_'));
    for (const auto& [suffix, target] : {std::pair<const char*, double*>{"_scale", &ch.scale}, {"_offset", &ch.offset}})
      for (const std::string& f : {d.sys + "/" + n + suffix, d.sys + "/" + type_name + suffix})
        if (access(f.c_str(), F_OK) == 0) {
          *target = ParseDouble(ReadSysfs(f), f);
          break;
        }
    d.channels.push_back(ch);
  }
  d.scan_bytes = sensor::ComputeIioLayout(&d.channels);
  for (size_t i = 0; i < d.channels.size(); ++i) {
    const std::string& n = d.channels[i].name;
    for (int a = 0; a < 3; ++a)
      if (n == want[static_cast<size_t>(a)]) d.axis[a] = static_cast<int>(i);
    if (n == "in_timestamp") d.timestamp = static_cast<int>(i);
  }
  for (int a = 0; a < 3; ++a)
    if (d.axis[a] < 0) throw std::runtime_error(key + ": " + want[static_cast<size_t>(a)] + " could not be enabled in " + se);
  d.scale = d.channels[static_cast<size_t>(d.axis[0])].scale;
  WriteSysfs(d.sys + "/buffer/length", "256", counters);
  WriteSysfs(d.sys + "/buffer/enable", "1", counters);
  return d;
}

}  // namespace

class IioSource final : public Source {
 public:
  IioSource(const Config& c, Counters* counters, sensor::CountScale* lsb) : counters_(counters) {
    std::string magn = c.iio_magn_device;
    if (magn.empty() && access((c.iio_root + "/sys/bus/iio/devices/" + c.iio_device + "/scan_elements/in_magn_x_en").c_str(), F_OK) == 0)
      magn = c.iio_device;
    same_dev_mag_ = magn == c.iio_device;
    // The accelerometer's device carries the gyro (and perhaps the magnetometer): one scan.
    inertial_ = same_dev_mag_ ? SetUpIio(c, c.iio_device, {"accel", "anglvel", "magn"}, counters)
                              : SetUpIio(c, c.iio_device, {"accel", "anglvel"}, counters);
    if (!magn.empty() && !same_dev_mag_) {
      mag_ = SetUpIio(c, magn, {"magn"}, counters);
      has_mag_dev_ = true;
    }
    // The gyro channels are in the inertial device's scan too (found by name).
    for (size_t i = 0; i < inertial_.channels.size(); ++i) {
      const std::string& n = inertial_.channels[i].name;
      for (int a = 0; a < 3; ++a) {
        if (n == std::string("in_anglvel_") + "xyz"[a]) gyro_axis_[a] = static_cast<int>(i);
        if (n == std::string("in_magn_") + "xyz"[a]) magn_axis_[a] = static_cast<int>(i);
      }
    }
    for (int a = 0; a < 3; ++a)
      if (gyro_axis_[a] < 0) throw std::runtime_error("iio.device: in_anglvel_" + std::string(1, "xyz"[a]) + " is not in the scan");
    lsb->accel = inertial_.scale;
    lsb->gyro = inertial_.channels[static_cast<size_t>(gyro_axis_[0])].scale;
    lsb->mag = 100 * (has_mag_dev_ ? mag_.scale : same_dev_mag_ ? inertial_.channels[static_cast<size_t>(magn_axis_[0])].scale : 0.0015);
    Open(&inertial_);
    if (has_mag_dev_) Open(&mag_);
  }
  ~IioSource() override {
    for (IioDevice* d : {&inertial_, &mag_})
      if (d->fd >= 0) close(d->fd);
  }
  std::string Describe() const override { return "iio:" + inertial_.dev + (has_mag_dev_ ? "+" + mag_.dev : ""); }
  bool has_magnetometer() const override { return has_mag_dev_ || same_dev_mag_; }
  bool reopening() const override { return inertial_.fd < 0; }
  bool Read(Acquired* out, bool* eof) override {
    *eof = false;
    if (!ready_.empty()) return Pop(out);
    if (inertial_.fd < 0) {  // gone: reopened at most every 100 ms
      if (MonotonicUs() < next_try_ || !Open(&inertial_)) {
        usleep(100000);
        return false;
      }
      counters_->reopens++;
    }
    if (has_mag_dev_ && mag_.fd < 0 && MonotonicUs() >= next_try_) Open(&mag_);
    pollfd p[2] = {{inertial_.fd, POLLIN, 0}, {mag_.fd, POLLIN, 0}};
    const int n = poll(p, has_mag_dev_ && mag_.fd >= 0 ? 2 : 1, 100);
    if (n <= 0) return false;
    if (has_mag_dev_ && mag_.fd >= 0 && (p[1].revents & (POLLIN | POLLHUP))) Drain(&mag_, true);
    if (p[0].revents & (POLLIN | POLLHUP)) Drain(&inertial_, false);
    return ready_.empty() ? false : Pop(out);
  }

 private:
  bool Open(IioDevice* d) {
    d->fd = open(d->dev.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (d->fd < 0) {
      counters_->Error("iio: " + d->dev + ": " + std::strerror(errno));
      return false;
    }
    d->buf.clear();
    return true;
  }
  bool Pop(Acquired* out) {
    *out = ready_.front();
    ready_.pop_front();
    return true;
  }
  void Drain(IioDevice* d, bool is_mag) {
    char b[8192];
    const ssize_t n = read(d->fd, b, sizeof b);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {  // the device went away (a FIFO: its writer)
      counters_->Error("iio: " + d->dev + ": " + (n == 0 ? std::string("end of data") : std::strerror(errno)) + "; reopening");
      close(d->fd);
      d->fd = -1;
      gap_pending_ = true;
      next_try_ = MonotonicUs() + 100000;
      return;
    }
    if (n < 0) return;
    d->buf.append(b, static_cast<size_t>(n));
    size_t at = 0;
    for (; at + d->scan_bytes <= d->buf.size(); at += d->scan_bytes) {
      const auto* scan = reinterpret_cast<const uint8_t*>(d->buf.data() + at);
      const int64_t t_us = d->timestamp >= 0 ? sensor::DecodeIioRaw(d->channels[static_cast<size_t>(d->timestamp)], scan) / 1000 : NowUtime();
      if (is_mag) {
        int32_t m[3];
        for (int a = 0; a < 3; ++a) m[a] = Count(sensor::DecodeIioRaw(d->channels[static_cast<size_t>(d->axis[a])], scan));
        last_mag_ = {m[0], m[1], m[2]};
        last_mag_t_ = t_us;
        have_mag_ = true;
        continue;
      }
      Acquired s;
      s.raw.device_time_us = t_us;
      for (int a = 0; a < 3; ++a) {
        s.raw.accel[a] = Count(sensor::DecodeIioRaw(d->channels[static_cast<size_t>(d->axis[a])], scan));
        s.raw.gyro[a] = Count(sensor::DecodeIioRaw(d->channels[static_cast<size_t>(gyro_axis_[a])], scan));
      }
      if (same_dev_mag_ && magn_axis_[0] >= 0) {
        for (int a = 0; a < 3; ++a) s.raw.mag[a] = Count(sensor::DecodeIioRaw(d->channels[static_cast<size_t>(magn_axis_[a])], scan));
      } else if (has_mag_dev_ && have_mag_ && std::llabs(t_us - last_mag_t_) <= 250000) {
        // The newest field (magnetometers update slower); older than 250 ms it is not used.
        for (int a = 0; a < 3; ++a) s.raw.mag[a] = last_mag_[static_cast<size_t>(a)];
      } else {
        s.raw.flags |= sensor::kRawMagAbsent;
      }
      s.utime = clock_.Update(t_us, NowUtime());
      s.gap_before = gap_pending_;
      gap_pending_ = false;
      ready_.push_back(s);
    }
    d->buf.erase(0, at);
    while (ready_.size() > 100000) ready_.pop_front();
  }
  int32_t Count(int64_t v) {
    if (v > INT32_MAX || v < INT32_MIN) {
      counters_->malformed++;
      return v > 0 ? INT32_MAX : INT32_MIN;
    }
    return static_cast<int32_t>(v);
  }
  Counters* counters_;
  IioDevice inertial_, mag_;
  int gyro_axis_[3] = {-1, -1, -1}, magn_axis_[3] = {-1, -1, -1};
  bool has_mag_dev_ = false, same_dev_mag_ = false, have_mag_ = false, gap_pending_ = false;
  int64_t next_try_ = 0, last_mag_t_ = 0;
  std::array<int32_t, 3> last_mag_{};
  sensor::DeviceClock clock_;
  std::deque<Acquired> ready_;
};

std::unique_ptr<Source> MakeIioSource(const Config& cfg, Counters* c, sensor::CountScale* lsb) {
  return std::make_unique<IioSource>(cfg, c, lsb);
}

sensor::Calibration LoadCalibration(const Config& cfg, const sensor::CountScale& sim_lsb) {
  std::string how = cfg.calibration;
  const bool factory_source = cfg.source == "xsens" || cfg.source == "xio" || cfg.source == "ximu3";
  if (how == "auto" && factory_source) return sensor::Calibration::Factory(cfg.sensor_id);
  if (how == "auto") {
    if (cfg.source == "sim") how = "sim-truth";
    else throw std::runtime_error("calibration: required for source = " + cfg.source + " (a file, or 'none')");
  }
  if (how == "none") return factory_source ? sensor::Calibration::Factory(cfg.sensor_id)
                                           : sensor::Calibration::Nominal(sim_lsb, cfg.sensor_id);
  if (how == "sim-truth") {
    // The exact inverse of the simulated board's scale, misalignment and iron, and its offsets.
    const sensor::ErrorModel e = SimErrors(cfg);
    sensor::Calibration c = sensor::Calibration::Nominal(e.lsb, cfg.sensor_id);
    const auto inv = e.ExactInverse();
    c.gyro.matrix = inv.gyro;
    c.gyro.offset = inv.gyro_offset;
    c.accel.matrix = inv.accel;
    c.accel.offset = inv.accel_offset;
    c.mag.matrix = inv.mag;
    c.mag.offset = inv.mag_offset;
    c.mag_present = e.has_magnetometer;
    c.field_strength_uT = cfg.sim_field_strength;
    c.field_dip_deg = cfg.sim_field_dip;
    c.quality["verdict"] = "sim-truth";
    return c;
  }
  std::string text;
  try {
    text = io::ReadFile(how);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("calibration: ") + e.what());
  }
  sensor::Calibration c;
  try {
    c = sensor::ParseCalibration(text, how);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("calibration: ") + e.what());
  }
  // Counts and SI samples need their own kind of calibration.
  if (factory_source != (c.source == "factory"))
    throw std::runtime_error("calibration: " + how + " is a '" + c.source + "' calibration; source = " + cfg.source +
                             (factory_source ? " is factory calibrated: use one with source = factory"
                                             : " delivers counts: use a six-position calibration (mocap-calibrate)"));
  // Another sensor's calibration would be applied silently to this one's counts.
  if (!c.sensor_id.empty() && c.sensor_id != cfg.sensor_id)
    throw std::runtime_error("calibration: " + how + " is the calibration of sensor '" + c.sensor_id +
                             "', this is sensor_id '" + cfg.sensor_id + "'");
  return c;
}

// ---------------------------------------------------------------------------------------------
// Calibrator

Calibrator::Calibrator(const sensor::Calibration& cal, bool calibrated, Counters* counters)
    : cal_(cal), calibrated_(calibrated), counters_(counters), flip_(cal.field_dip_deg) {}

Calibrator::Out Calibrator::Apply(const Acquired& a, double dt) {
  Out o;
  const bool mag = !(a.raw.flags & sensor::kRawMagAbsent) && cal_.mag_present;
  if (a.si) {  // factory calibrated: the corrections only (identity unless the file has a fit)
    o.gyro = cal_.gyro.matrix * (a.gyro_si - cal_.gyro.offset);
    o.accel = cal_.accel.matrix * (a.accel_si - cal_.accel.offset);
    o.mag = mag ? cal_.mag.matrix * (a.mag_si - cal_.mag.offset) : Vec3{NAN, NAN, NAN};
  } else {
    o.gyro = cal_.gyro.Apply(a.raw.gyro);
    o.accel = cal_.accel.Apply(a.raw.accel);
    o.mag = mag ? cal_.mag.Apply(a.raw.mag) : Vec3{NAN, NAN, NAN};
  }
  o.flags = static_cast<int32_t>(a.raw.flags & (sensor::kRawGyroSaturated | sensor::kRawAccelSaturated |
                                               sensor::kRawMagSaturated));
  if (!mag) o.flags |= 8;  // FLAG_MAG_INVALID
  if (!calibrated_) o.flags |= 32;
  if (a.gap_before) o.flags |= 64;
  if (o.flags & 7) counters_->saturated++;
  // A calibrated sample beyond any worn sensor's range (mocap::limits) or not finite is damaged
  // (a corrupt line that parsed, a bad calibration): counted as malformed, never published.
  if (!limits::Within(o.gyro, limits::kMaxGyroRadS) || !limits::Within(o.accel, limits::kMaxAccelMs2) ||
      (mag && !limits::Within(o.mag, limits::kMaxMagUt))) {
    o.valid = false;
    counters_->malformed++;
    counters_->Error("sample out of range (|gyro| > 4000 deg/s, |accel| > 400 m/s^2 or |mag| > 5000 uT, or not a number): not published");
    return o;
  }
  if (mag) {
    const bool was = flipped_;
    flipped_ = flip_.Update(o.accel, o.mag, dt);
    if (flipped_) o.flags |= 16 | 8;  // FLAG_MAG_FLIPPED | FLAG_MAG_INVALID
    if (flipped_ && !was) {
      o.flip_detected_now = true;
      counters_->mag_flips++;
      counters_->Error("magnetometer polarity flipped (upset field): set/reset needed");
    }
  }
  return o;
}

void FillMarg(const Acquired& a, const Calibrator::Out& c, int64_t seq, marg_sample_t* m) {
  m->utime = a.utime;
  m->seq = seq;
  for (int i = 0; i < 3; ++i) {
    m->gyro[i] = c.gyro[i];
    m->accel[i] = c.accel[i];
    m->mag[i] = c.mag[i];
  }
  m->temperature = a.raw.temperature;
  m->flags = c.flags;
}

void FillRaw(const Acquired& a, int64_t seq, marg_raw_sample_t* r) {
  r->utime = a.utime;
  r->seq = seq;
  for (int i = 0; i < 3; ++i) {
    r->gyro[i] = a.raw.gyro[i];
    r->accel[i] = a.raw.accel[i];
    r->mag[i] = (a.raw.flags & sensor::kRawMagAbsent) ? marg_raw_sample_t::MAG_ABSENT : a.raw.mag[i];
  }
  r->temperature = a.raw.temperature;
  r->device_time = a.raw.device_time_us;
  r->flags = static_cast<int32_t>(a.raw.flags & 7);
}

Acquired FromRaw(const marg_raw_sample_t& r, bool gap_before) {
  Acquired a;
  a.utime = r.utime;
  a.gap_before = gap_before;
  for (int i = 0; i < 3; ++i) {
    a.raw.gyro[i] = r.gyro[i];
    a.raw.accel[i] = r.accel[i];
    a.raw.mag[i] = r.mag[i];
  }
  a.raw.flags = static_cast<uint32_t>(r.flags & 7);
  if (r.mag[0] == marg_raw_sample_t::MAG_ABSENT) a.raw.flags |= sensor::kRawMagAbsent;
  a.raw.temperature = r.temperature;
  a.raw.device_time_us = r.device_time;
  return a;
}

}  // namespace mocap::sensord
