#include "mocap/ops/recording_import.h"

#include <algorithm>
#include <cctype>
#include <ctime>
#include <filesystem>
#include <stdexcept>

#include "mocap/common/channels.h"
#include "mocap/common/key_value.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/line_reader.h"
#include "mocap/segment_orientation_t.hpp"
#include "sensord.h"

namespace mocap::ops {
namespace {

namespace fs = std::filesystem;

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// Lower case, letters and digits only, words separated by one '_'.
std::string Words(std::string_view s) {
  std::string o;
  for (char c : s) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      o += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!o.empty() && o.back() != '_') {
      o += '_';
    }
  }
  while (!o.empty() && o.back() == '_') o.pop_back();
  return o;
}

bool IsHexId(const std::string& s) {
  if (s.size() < 6 || s.size() > 16) return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; });
}

// "Left Foot 64F0EBCE (UDP)" -> name "Left Foot", id "64F0EBCE".
void ParseXioFolderName(const std::string& folder, TrialDevice* d) {
  std::string n = folder;
  const size_t paren = n.rfind(" (");
  if (paren != std::string::npos && n.back() == ')') n = n.substr(0, paren);
  const size_t sp = n.rfind(' ');
  if (sp != std::string::npos && IsHexId(n.substr(sp + 1))) {
    d->id = Upper(n.substr(sp + 1));
    d->name = n.substr(0, sp);
  } else {
    d->name = n;
  }
}

// Command.json: [{"ping":{"interface":"UDP","name":"Pelvis","sn":"64F0EDBF"}}, {"time":"2023-09-16 02:06:25"}]
// The string value of the first "key" (at most 64 characters), "" when there is none.
std::string JsonString(const std::string& text, const std::string& key) {
  const std::string quoted = "\"" + key + "\"";
  for (size_t at = text.find(quoted); at != std::string::npos; at = text.find(quoted, at + 1)) {
    size_t i = at + quoted.size();
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i >= text.size() || text[i] != ':') continue;
    ++i;
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i >= text.size() || text[i] != '"') continue;
    const size_t end = text.find('"', i + 1);
    if (end == std::string::npos || end - i - 1 > 64) return "";
    return text.substr(i + 1, end - i - 1);
  }
  return "";
}

std::string Trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  size_t i = 0;
  while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  return s.substr(i);
}

int64_t ParseUtcTime(const std::string& t) {
  std::tm tm{};
  int y, mo, d, h, mi, s;
  if (std::sscanf(t.c_str(), "%d-%d-%d %d:%d:%d", &y, &mo, &d, &h, &mi, &s) != 6) return 0;
  if (y < 1971 || y > 2200 || mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || s > 60) return 0;
  tm.tm_year = y - 1900, tm.tm_mon = mo - 1, tm.tm_mday = d, tm.tm_hour = h, tm.tm_min = mi, tm.tm_sec = s;
  return static_cast<int64_t>(timegm(&tm)) * 1000000;
}

bool HasFile(const fs::path& dir, const std::string& stem) {
  std::error_code ec;
  return fs::is_regular_file(dir / (stem + ".csv"), ec) || fs::is_regular_file(dir / (stem + ".csv.gz"), ec);
}

}  // namespace

Trial FindXioTrial(const std::string& folder) {
  Trial t;
  t.kind = "xio";
  std::error_code ec;
  fs::directory_iterator it(folder, ec);
  if (ec) throw std::runtime_error("cannot read " + folder + ": " + ec.message());
  for (const auto& e : it) {
    if (!e.is_directory(ec) || !HasFile(e.path(), "Inertial")) continue;
    TrialDevice d;
    d.path = e.path().string();
    ParseXioFolderName(e.path().filename().string(), &d);
    std::string cmd;
    try {
      cmd = io::ReadFile((e.path() / "Command.json").string());
    } catch (const std::exception&) {
    }
    if (d.id.empty()) d.id = Upper(JsonString(cmd, "sn"));
    if (d.name.empty()) d.name = JsonString(cmd, "name");
    if (d.id.empty()) d.id = Upper(Words(e.path().filename().string()));
    if (t.clock_set_utime == 0) t.clock_set_utime = ParseUtcTime(JsonString(cmd, "time"));
    t.devices.push_back(d);
  }
  if (t.devices.empty())
    throw std::runtime_error(folder + ": no x-IMU3 device folder in it (a subfolder with Inertial.csv)");
  std::sort(t.devices.begin(), t.devices.end(), [](const auto& a, const auto& b) { return a.path < b.path; });
  return t;
}

Trial FindXsensTrial(const std::string& prefix_in) {
  std::string prefix = prefix_in;
  while (!prefix.empty() && prefix.back() == '_') prefix.pop_back();
  const fs::path p(prefix);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string base = p.filename().string();
  Trial t;
  t.kind = "xsens";
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) throw std::runtime_error("cannot read " + dir.string() + ": " + ec.message());
  for (const auto& e : it) {
    const std::string f = e.path().filename().string();
    if (f.size() < base.size() + 6 || f.compare(0, base.size(), base) != 0 || f[base.size()] != '_') continue;
    const bool gz = f.size() > 7 && f.compare(f.size() - 7, 7, ".txt.gz") == 0;
    if (!gz && (f.size() < 4 || f.compare(f.size() - 4, 4, ".txt") != 0)) continue;
    const std::string id = f.substr(base.size() + 1, f.size() - base.size() - (gz ? 8 : 5));
    if (!IsHexId(id)) continue;
    t.devices.push_back({Upper(id), "", e.path().string()});
  }
  if (t.devices.empty())
    throw std::runtime_error(prefix_in + ": no Xsens export " + base + "_<DeviceId>.txt (or .txt.gz) in " + dir.string());
  std::sort(t.devices.begin(), t.devices.end(), [](const auto& a, const auto& b) { return a.path < b.path; });
  return t;
}

std::optional<Segment> SegmentFromBodyName(std::string_view name) {
  std::string w = Words(name);
  if (auto s = SegmentFromName(w)) return s;
  // OpenSim IMU names end in "_imu".
  if (w.size() > 4 && w.compare(w.size() - 4, 4, "_imu") == 0) w = w.substr(0, w.size() - 4);
  struct Alias {
    const char* name;
    Segment s;
  };
  static const Alias kCentral[] = {
      {"pelvis", Segment::kPelvis}, {"sacrum", Segment::kPelvis}, {"hips", Segment::kPelvis},
      {"hip", Segment::kPelvis},    {"torso", Segment::kChest},   {"trunk", Segment::kChest},
      {"chest", Segment::kChest},   {"sternum", Segment::kChest}, {"thorax", Segment::kChest},
      {"head", Segment::kHead},
  };
  for (const auto& a : kCentral)
    if (w == a.name) return a.s;
  // Sided names: a side word (left/l, right/r) before or after the part.
  bool left = false, right = false;
  std::string part;
  size_t i = 0;
  while (i <= w.size()) {
    const size_t j = std::min(w.find('_', i), w.size());
    const std::string tok = w.substr(i, j - i);
    if (tok == "left" || tok == "l") left = true;
    else if (tok == "right" || tok == "r") right = true;
    else if (!tok.empty()) part += (part.empty() ? "" : "_") + tok;
    i = j + 1;
  }
  if (left == right) return std::nullopt;
  static const struct {
    const char* part;
    Segment l, r;
  } kSided[] = {
      {"upper_leg", Segment::kLeftThigh, Segment::kRightThigh},   {"thigh", Segment::kLeftThigh, Segment::kRightThigh},
      {"femur", Segment::kLeftThigh, Segment::kRightThigh},       {"lower_leg", Segment::kLeftShank, Segment::kRightShank},
      {"shank", Segment::kLeftShank, Segment::kRightShank},       {"shin", Segment::kLeftShank, Segment::kRightShank},
      {"tibia", Segment::kLeftShank, Segment::kRightShank},       {"foot", Segment::kLeftFoot, Segment::kRightFoot},
      {"calcn", Segment::kLeftFoot, Segment::kRightFoot},         {"talus", Segment::kLeftFoot, Segment::kRightFoot},
      {"upper_arm", Segment::kLeftUpperArm, Segment::kRightUpperArm},
      {"humerus", Segment::kLeftUpperArm, Segment::kRightUpperArm},
      {"arm", Segment::kLeftUpperArm, Segment::kRightUpperArm},
      {"forearm", Segment::kLeftForearm, Segment::kRightForearm}, {"lower_arm", Segment::kLeftForearm, Segment::kRightForearm},
      {"radius", Segment::kLeftForearm, Segment::kRightForearm},  {"ulna", Segment::kLeftForearm, Segment::kRightForearm},
      {"hand", Segment::kLeftHand, Segment::kRightHand},
  };
  for (const auto& a : kSided)
    if (part == a.part) return left ? a.l : a.r;
  return std::nullopt;
}

std::map<std::string, Segment> ParseDeviceMap(std::string_view text, const std::string& source) {
  std::map<std::string, Segment> m;
  auto add = [&](std::string key, const std::string& seg, const std::string& where) {
    const auto s = SegmentFromBodyName(seg);
    if (!s) throw std::invalid_argument(where + ": '" + seg + "' is not a body segment mocap knows");
    if (!key.empty() && key[0] == '_') key = key.substr(1);
    if (key.empty()) throw std::invalid_argument(where + ": an empty device name");
    m[Upper(key)] = *s;
  };
  const std::string t(text);
  if (t.find("<XsensDataReaderSettings") != std::string::npos || t.find("<ExperimentalSensor") != std::string::npos) {
    // OpenSense: comments removed first (the example files comment sensors out). Plain string
    // search, linear in the text (a regex engine's backtracking would not be, on a hostile file).
    std::string plain;
    for (size_t i = 0; i < t.size();) {
      const size_t c = t.find("<!--", i);
      plain.append(t, i, c == std::string::npos ? std::string::npos : c - i);
      if (c == std::string::npos) break;
      const size_t e = t.find("-->", c + 4);
      if (e == std::string::npos) throw std::invalid_argument(source + ": a comment '<!--' that does not end");
      i = e + 3;
    }
    int n = 0;
    const std::string open = "<ExperimentalSensor", inner = "<name_in_model>", inner_end = "</name_in_model>";
    for (size_t at = plain.find(open); at != std::string::npos; at = plain.find(open, at + open.size())) {
      const size_t tag_end = plain.find('>', at);
      if (tag_end == std::string::npos) break;
      const std::string tag = plain.substr(at, tag_end - at);
      const size_t q1 = tag.find("name=\"");
      const size_t q2 = q1 == std::string::npos ? std::string::npos : tag.find('"', q1 + 6);
      if (q2 == std::string::npos) continue;  // <ExperimentalSensors> (the list), or no name
      const std::string name = tag.substr(q1 + 6, q2 - q1 - 6);
      const size_t next = plain.find(open, tag_end);
      const size_t m1 = plain.find(inner, tag_end);
      const size_t m2 = m1 == std::string::npos ? std::string::npos : plain.find(inner_end, m1);
      if (m2 == std::string::npos || (next != std::string::npos && m1 > next))
        throw std::invalid_argument(source + ": ExperimentalSensor " + name + " has no <name_in_model>");
      const std::string model = Trim(plain.substr(m1 + inner.size(), m2 - m1 - inner.size()));
      add(name, model, source + ": ExperimentalSensor " + name);
      ++n;
    }
    if (n == 0) throw std::invalid_argument(source + ": no <ExperimentalSensor name=...><name_in_model> element");
    return m;
  }
  for (const KeyValue& kv : ParseKeyValues(text, source)) add(kv.key, kv.value, kv.where);
  return m;
}

std::vector<DeviceAssignment> AssignSegments(const Trial& trial, const std::map<std::string, Segment>& mapping,
                                             std::vector<std::string>* unmapped, std::vector<std::string>* unused) {
  std::vector<DeviceAssignment> out;
  std::map<std::string, bool> used;
  for (const auto& kv : mapping) used[kv.first] = false;
  for (const TrialDevice& d : trial.devices) {
    std::optional<Segment> s;
    std::string how;
    for (const std::string& key : {Upper(d.id), Upper(d.name)}) {
      auto it = key.empty() ? mapping.end() : mapping.find(key);
      if (it != mapping.end()) {
        s = it->second;
        how = "mapping";
        used[it->first] = true;
        break;
      }
    }
    if (!s && !d.name.empty()) {
      s = SegmentFromBodyName(d.name);
      how = "name";
    }
    if (!s) {
      if (unmapped) unmapped->push_back(d.id);
      continue;
    }
    for (const auto& o : out)
      if (o.segment == *s)
        throw std::invalid_argument("devices " + o.device.id + " and " + d.id + " both map to " +
                                    std::string(SegmentName(*s)));
    out.push_back({d, *s, how});
  }
  if (unused)
    for (const auto& [k, u] : used)
      if (!u) unused->push_back(k);
  if (out.empty()) {
    std::string ids;
    for (const auto& d : trial.devices) ids += " " + d.id;
    throw std::invalid_argument("no device of the trial maps to a segment (devices:" + ids +
                                "): give a mapping (--map FILE or --segment DEVICE=SEGMENT)");
  }
  return out;
}

ImportResult ImportTrial(const Trial& trial, const std::vector<DeviceAssignment>& devices, const ImportOptions& o,
                         const std::string& out_log) {
  if (!channels::IsValidWearerName(o.wearer)) throw std::invalid_argument("wearer: '" + o.wearer + "' is not a valid name");
  struct Event {
    int64_t utime;
    int order;  // device index * 2 + (0 MARG, 1 REF): ties keep the devices' order
    std::string channel;
    std::vector<uint8_t> data;
  };
  std::vector<Event> events;
  ImportResult res;
  // Every device first: the trial's first device time is the origin of all of them.
  std::vector<sensord::Config> cfgs;
  std::vector<sensord::RecordedDevice> recs;
  std::vector<int64_t> malformed;
  for (size_t i = 0; i < devices.size(); ++i) {
    const DeviceAssignment& a = devices[i];
    sensord::Config cfg;
    cfg.source = trial.kind;
    cfg.wearer = o.wearer;
    cfg.segment = std::string(SegmentName(a.segment));
    cfg.sensor_id = trial.kind + "-" + a.device.id;
    cfg.xio_folder = a.device.path;
    cfg.xsens_file = a.device.path;
    cfg.xio_mag_scale = cfg.xsens_mag_scale = o.mag_scale;
    auto cal_it = o.calibration.find(cfg.sensor_id);
    if (cal_it != o.calibration.end()) {
      cfg.calibration = cal_it->second;
    } else if (!o.calibration_dir.empty()) {
      const std::string f = o.calibration_dir + "/" + cfg.sensor_id + ".cal";
      std::error_code ec;
      if (fs::exists(f, ec)) cfg.calibration = f;
    }
    sensord::Counters counters;
    recs.push_back(trial.kind == "xio" ? sensord::LoadXioRecording(cfg, &counters)
                                       : sensord::LoadXsensRecording(cfg, &counters));
    malformed.push_back(counters.malformed);
    cfgs.push_back(cfg);
    if (o.progress) o.progress(static_cast<int>(i + 1), static_cast<int>(devices.size()));
  }
  int64_t t0 = INT64_MAX;
  for (const auto& r : recs) t0 = std::min(t0, r.samples.front().t_us);
  const int64_t start = o.start_utime > 0 ? o.start_utime
                        : trial.clock_set_utime > 0 ? trial.clock_set_utime
                                                    : int64_t{946684800} * 1000000;  // 2000-01-01T00:00:00Z
  for (size_t i = 0; i < devices.size(); ++i) {
    const DeviceAssignment& a = devices[i];
    const sensord::Config& cfg = cfgs[i];
    ImportedDevice d;
    d.assignment = a;
    d.sensor_id = cfg.sensor_id;
    if (cfg.calibration != "auto") d.calibration = cfg.calibration;
    sensor::Calibration cal;
    try {
      cal = sensord::LoadCalibration(cfg, sensor::CountScale{});
    } catch (const std::exception& e) {
      throw std::invalid_argument(e.what());
    }
    cal.sensor_id = cfg.sensor_id;
    sensord::Counters counters;
    sensord::Calibrator calib(cal, true, &counters);
    marg_sample_t m;
    m.sensor_id = cfg.sensor_id;
    m.wearer = o.wearer;
    m.segment = static_cast<int8_t>(a.segment);
    segment_orientation_t r;
    r.sensor_id = cfg.sensor_id;
    r.wearer = o.wearer;
    r.segment = static_cast<int8_t>(a.segment);
    for (int k = 0; k < 3; ++k) r.gyro_bias[k] = 0;
    r.flags = 0;
    const std::string ch_marg = channels::Marg(o.wearer, a.segment, o.channel_prefix);
    const std::string ch_ref = channels::Reference(o.wearer, a.segment, o.channel_prefix);
    int64_t seq = 0, last = -1;
    for (const sensord::RecordedSample& s : recs[i].samples) {
      sensord::Acquired acq = sensord::ToAcquired(s);
      acq.utime = start + (s.t_us - t0);
      const double dt = last < 0 ? 0.0 : 1e-6 * static_cast<double>(s.t_us - last);
      last = s.t_us;
      const sensord::Calibrator::Out c = calib.Apply(acq, dt);
      if (!c.valid) continue;  // counted malformed by the calibrator
      sensord::FillMarg(acq, c, seq++, &m);
      if (s.gap_before) ++d.gaps;
      Event e{acq.utime, static_cast<int>(2 * i), ch_marg, {}};
      e.data.resize(static_cast<size_t>(m.getEncodedSize()));
      m.encode(e.data.data(), 0, static_cast<int>(e.data.size()));
      events.push_back(std::move(e));
      ++d.samples;
      if (o.reference && s.q_device_ned) {
        r.utime = acq.utime;
        const Quat q = *s.q_device_ned;
        const double qa[4] = {q.w, q.x, q.y, q.z};
        for (int k = 0; k < 4; ++k) r.q_ws[k] = r.q_wsensor[k] = qa[k];
        Event f{acq.utime, static_cast<int>(2 * i + 1), ch_ref, {}};
        f.data.resize(static_cast<size_t>(r.getEncodedSize()));
        r.encode(f.data.data(), 0, static_cast<int>(f.data.size()));
        events.push_back(std::move(f));
        ++d.references;
      }
    }
    d.malformed = malformed[i] + counters.malformed;
    d.rate_hz = recs[i].rate_hz;
    res.devices.push_back(d);
  }
  if (events.empty()) throw std::runtime_error("the trial has no valid sample");
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return a.utime != b.utime ? a.utime < b.utime : a.order < b.order;
  });
  io::LcmLogWriter w(out_log);
  for (const Event& e : events) {
    w.Write(e.channel, e.utime, e.data.data(), e.data.size());
    ++res.events;
  }
  w.Close();
  res.first_utime = events.front().utime;
  res.last_utime = events.back().utime;
  return res;
}

}  // namespace mocap::ops
