// mocap-import: a multi-sensor recording of another system (an x-IMU3 GUI session folder, an Xsens
// MT Manager trial) into an LCM log of mocap's calibrated samples, for mocap-replay.
#include <cstdio>
#include <ctime>
#include <map>
#include <iostream>
#include <string>
#include <vector>

#include "mocap/common/flags.h"
#include "mocap/common/json.h"
#include "mocap/common/number.h"
#include "mocap/io/line_reader.h"
#include "mocap/io/progress.h"
#include "mocap/ops/recording_import.h"

using namespace mocap;

namespace {

const char* kSummary =
    "Turns a multi-sensor recording made by another system into an LCM log of mocap's calibrated\n"
    "samples, as one mocap-sensord per device would have published them (the daemon's own sources\n"
    "and calibrator): MOCAP/<wearer>/<segment>/MARG per device, merged in the devices' shared time,\n"
    "and each device's own orientation estimate (its AHRS, a second opinion) on\n"
    "MOCAP/<wearer>/<segment>/REF. mocap-replay fuses the log; mocap-gait-eval scores the result.\n"
    "  --xio DIR       an x-IMU3 GUI session folder: one subfolder per device, named\n"
    "                  \"<name> <serial> (<interface>)\" (Inertial.csv, Magnetometer.csv, Quaternion.csv,\n"
    "                  plain or .gz)\n"
    "  --xsens PREFIX  an Xsens MT Manager trial: the text exports PREFIX_<DeviceId>.txt (or .txt.gz)\n"
    "Which device is which segment: --map FILE (mocap's \"DEVICE = SEGMENT\" lines, or an OpenSense\n"
    "XsensDataReaderSettings XML), then --segment DEVICE=SEGMENT, then the device's name (\"Left\n"
    "Upper Leg\" is l_thigh). DEVICE is a serial number / device id or an x-IMU3 device name; SEGMENT a\n"
    "mocap segment name (l_thigh) or another system's (femur_l_imu, Left Shin, ...). Devices that\n"
    "map to nothing are left out and named. Factory calibrated: a calibration file (source =\n"
    "factory) adds a magnetometer fit on top. Sensor ids are xio-<serial> / xsens-<device id>.";

int64_t ParseStart(const std::string& v) {
  double unix_s = 0;
  if (ParseNumber(v, &unix_s)) {
    if (unix_s < 1 || unix_s > 8.0e9) throw FlagError("--start: Unix seconds within 1970..2223, got '" + v + "'");
    return static_cast<int64_t>(unix_s * 1e6);
  }
  int y, mo, d, h, mi;
  double s;
  if (std::sscanf(v.c_str(), "%d-%d-%d%*[ T]%d:%d:%lf", &y, &mo, &d, &h, &mi, &s) != 6 || y < 1971 || y > 2200 || mo < 1 ||
      mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || s < 0 || s >= 61)
    throw FlagError("--start: 'YYYY-MM-DD HH:MM:SS' (UTC) or Unix seconds, got '" + v + "'");
  std::tm tm{};
  tm.tm_year = y - 1900, tm.tm_mon = mo - 1, tm.tm_mday = d, tm.tm_hour = h, tm.tm_min = mi;
  return static_cast<int64_t>(timegm(&tm)) * 1000000 + static_cast<int64_t>(s * 1e6);
}

std::string DefaultOut(std::string in) {
  while (!in.empty() && in.back() == '/') in.pop_back();
  const size_t slash = in.find_last_of('/');
  return (slash == std::string::npos ? in : in.substr(slash + 1)) + ".lcmlog";
}

}  // namespace

int main(int argc, char** argv) {
  std::string xio, xsens, map_file, out, start, json_file;
  std::vector<std::pair<std::string, std::string>> segment_flags;
  ops::ImportOptions opt;
  bool no_reference = false, quiet = false;
  FlagParser flags("mocap-import", kSummary);
  flags.AddExit(exit_code::kOk, "written");
  flags.AddExit(exit_code::kFailure, "an input could not be read or the log not written");
  flags.AddExit(exit_code::kUsage, "bad flags, mapping or calibration (the message names it)");
  flags.AddString("xio", 0, &xio, "DIR", "x-IMU3 GUI session folder");
  flags.AddString("xsens", 0, &xsens, "PREFIX", "Xsens trial: the files PREFIX_<DeviceId>.txt[.gz]");
  flags.AddString("map", 'm', &map_file, "FILE", "device -> segment mapping (mocap's or OpenSense's XML)");
  flags.AddKeyValue("segment", 0, "DEVICE=SEGMENT", "map one device (repeatable; after --map)",
                    [&](const std::string& k, const std::string& v) { segment_flags.emplace_back(k, v); });
  flags.AddString("wearer", 'w', &opt.wearer, "NAME", "wearer name in the channels (default wearer1)");
  flags.AddString("out", 'o', &out, "FILE", "LCM log to write (default: the folder's or prefix's name + .lcmlog)");
  flags.AddString("start", 0, &start, "TIME",
                  "utime of the first sample: 'YYYY-MM-DD HH:MM:SS' UTC or Unix seconds (default: the time the "
                  "x-IMU3 GUI set in the devices, Command.json; else 2000-01-01 00:00:00)");
  flags.AddDouble("mag-scale", 0, &opt.mag_scale, "uT per magnetometer unit of the device (default 50)");
  flags.AddKeyValue("calibration", 0, "ID=FILE", "calibration file of sensor ID (repeatable)",
                    [&](const std::string& id, const std::string& file) { opt.calibration[id] = file; });
  flags.AddString("calibration-dir", 0, &opt.calibration_dir, "DIR", "calibration files as DIR/<sensor id>.cal, where present");
  flags.AddString("prefix", 0, &opt.channel_prefix, "TEXT", "channel prefix");
  flags.AddBool("no-reference", 0, &no_reference, "do not write the devices' own orientations (REF)");
  flags.AddString("json", 0, &json_file, "FILE", "also write what was imported as JSON");
  flags.AddBool("quiet", 'q', &quiet, "no progress bar");
  ops::Trial trial;
  std::vector<ops::DeviceAssignment> assigned;
  std::vector<std::string> unmapped, unused;
  std::map<std::string, Segment> mapping;
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (!pos.empty()) throw FlagError("unexpected argument '" + pos[0] + "'");
    if (xio.empty() == xsens.empty()) throw FlagError("give one recording: --xio DIR or --xsens PREFIX");
    if (!(opt.mag_scale > 0 && opt.mag_scale < 1e4)) throw FlagError("--mag-scale: a positive uT per unit");
    if (!start.empty()) opt.start_utime = ParseStart(start);
    opt.reference = !no_reference;
    if (!map_file.empty()) mapping = ops::ParseDeviceMap(io::ReadFile(map_file), map_file);
    for (const auto& [k, v] : segment_flags) {
      const auto m = ops::ParseDeviceMap(k + " = " + v, "--segment " + k + "=" + v);
      for (const auto& kv : m) mapping[kv.first] = kv.second;
    }
    if (out.empty()) out = DefaultOut(xio.empty() ? xsens : xio);
  } catch (const std::exception& e) {
    std::cerr << "mocap-import: " << e.what() << "\n";
    return exit_code::kUsage;
  }
  try {
    trial = xio.empty() ? ops::FindXsensTrial(xsens) : ops::FindXioTrial(xio);
  } catch (const std::exception& e) {
    std::cerr << "mocap-import: " << e.what() << "\n";
    return exit_code::kFailure;
  }
  try {
    assigned = ops::AssignSegments(trial, mapping, &unmapped, &unused);
  } catch (const std::exception& e) {
    std::cerr << "mocap-import: " << e.what() << "\n";
    return exit_code::kUsage;
  }
  for (const auto& id : unmapped) std::fprintf(stderr, "mocap-import: device %s maps to no segment: left out\n", id.c_str());
  for (const auto& k : unused) std::fprintf(stderr, "mocap-import: mapping entry %s matches no device of the trial\n", k.c_str());
  io::Progress bar("mocap-import", !quiet);
  opt.progress = [&](int done, int total) {
    bar.Update(static_cast<double>(done) / total, std::to_string(done) + "/" + std::to_string(total) + " devices");
  };
  ops::ImportResult r;
  try {
    r = ops::ImportTrial(trial, assigned, opt, out);
  } catch (const std::invalid_argument& e) {
    bar.Finish();
    std::cerr << "mocap-import: " << e.what() << "\n";
    return exit_code::kUsage;
  } catch (const std::exception& e) {
    bar.Finish();
    std::cerr << "mocap-import: " << e.what() << "\n";
    return exit_code::kFailure;
  }
  bar.Finish();
  std::printf("%-14s %-10s %-8s %8s %8s %6s %9s %5s  %s\n", "segment", "device", "mapped by", "samples", "rate Hz",
              "gaps", "malformed", "REF", "calibration");
  Json j;
  j.BeginObject().Key("log").String(out).Key("kind").String(trial.kind).Key("wearer").String(opt.wearer);
  j.Key("events").Integer(r.events).Key("first_utime").Integer(r.first_utime).Key("last_utime").Integer(r.last_utime);
  j.Key("devices").BeginArray();
  for (const auto& d : r.devices) {
    const std::string seg(SegmentName(d.assignment.segment));
    std::printf("%-14s %-10s %-8s %8lld %8.1f %6lld %9lld %5s  %s\n", seg.c_str(), d.assignment.device.id.c_str(),
                d.assignment.how.c_str(), static_cast<long long>(d.samples), d.rate_hz, static_cast<long long>(d.gaps),
                static_cast<long long>(d.malformed), d.references ? "yes" : "no",
                d.calibration.empty() ? "factory" : d.calibration.c_str());
    j.BeginObject().Key("segment").String(seg).Key("device").String(d.assignment.device.id);
    j.Key("name").String(d.assignment.device.name).Key("sensor_id").String(d.sensor_id);
    j.Key("mapped_by").String(d.assignment.how).Key("samples").Integer(d.samples).Key("rate_hz").Number(d.rate_hz, 2);
    j.Key("gaps").Integer(d.gaps).Key("malformed").Integer(d.malformed).Key("references").Integer(d.references);
    j.Key("calibration").String(d.calibration.empty() ? "factory" : d.calibration).EndObject();
  }
  j.EndArray();
  j.Key("unmapped").BeginArray();
  for (const auto& u : unmapped) j.String(u);
  j.EndArray().EndObject();
  std::printf("mocap-import: %s: %zu devices, %.1f s, %lld events\n", out.c_str(), r.devices.size(),
              1e-6 * static_cast<double>(r.last_utime - r.first_utime), static_cast<long long>(r.events));
  if (!json_file.empty()) {
    try {
      io::WriteFile(json_file, j.str());
    } catch (const std::exception& e) {
      std::cerr << "mocap-import: " << e.what() << "\n";
      return exit_code::kFailure;
    }
  }
  return exit_code::kOk;
}
