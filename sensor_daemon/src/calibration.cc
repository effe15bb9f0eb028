#include "mocap/sensor/calibration.h"
#include "mocap/common/number.h"

#include "mocap/common/key_value.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace mocap::sensor {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::vector<double> Numbers(std::string_view v, size_t n, const std::string& where) {
  std::vector<double> out;
  while (true) {
    v = Trim(v);
    if (v.empty()) break;
    size_t e = 0;
    while (e < v.size() && !std::isspace(static_cast<unsigned char>(v[e]))) ++e;
    double d = 0;
    if (!ParseNumber(v.substr(0, e), &d))
      throw std::invalid_argument(where + ": '" + std::string(v.substr(0, e)) + "' is not a number");
    out.push_back(d);
    v.remove_prefix(e);
  }
  if (out.size() != n)
    throw std::invalid_argument(where + ": expected " + std::to_string(n) + " numbers, got " +
                                std::to_string(out.size()));
  return out;
}

// The shortest text that reads back as the same double: a file gives exactly the calibration
// that was written (a replay recalibrating raw samples reproduces the daemon's numbers).
std::string Fmt(double v) {
  char b[40];
  for (int digits = 10; digits <= 17; ++digits) {
    std::snprintf(b, sizeof b, "%.*g", digits, v);
    double back = 0;
    if (ParseNumber(b, &back, NonFinite::kAccept) && back == v) break;
  }
  return b;
}
std::string Fmt(Vec3 v) { return Fmt(v.x) + " " + Fmt(v.y) + " " + Fmt(v.z); }
std::string Fmt(const Mat3& M) {
  std::string s;
  for (int r = 0; r < 3; ++r) {
    if (r) s += "  ";
    s += Fmt(M.m[r][0]) + " " + Fmt(M.m[r][1]) + " " + Fmt(M.m[r][2]);
  }
  return s;
}

}  // namespace

Vec3 TriadCalibration::Apply(Vec3 nominal) const { return matrix * (nominal - offset); }
Vec3 TriadCalibration::Apply(const int32_t c[3]) const {
  return Apply(Vec3{lsb * c[0], lsb * c[1], lsb * c[2]});
}

Calibration Calibration::Nominal(const CountScale& lsb, const std::string& id) {
  Calibration c;
  c.sensor_id = id;
  c.gyro.lsb = lsb.gyro;
  c.accel.lsb = lsb.accel;
  c.mag.lsb = lsb.mag;
  return c;
}

Calibration Calibration::Factory(const std::string& id) {
  Calibration c;
  c.sensor_id = id;
  c.source = "factory";
  return c;
}

std::string FormatCalibration(const Calibration& c) {
  std::ostringstream o;
  o << "# mocap sensor calibration. calibrated = matrix * (counts * lsb - offset)\n";
  o << "format = mocap-calibration-1\n";
  o << "sensor_id = " << c.sensor_id << "\n";
  if (c.source != "six-position") o << "source = " << c.source << "\n";
  auto triad = [&](const char* name, const TriadCalibration& t, const char* unit) {
    o << name << ".lsb = " << Fmt(t.lsb) << "    # " << unit << " per count\n";
    o << name << ".offset = " << Fmt(t.offset) << "    # " << unit << "\n";
    o << name << ".matrix = " << Fmt(t.matrix) << "\n";
  };
  triad("gyro", c.gyro, "rad/s");
  triad("accel", c.accel, "m/s^2");
  o << "mag.present = " << (c.mag_present ? "true" : "false") << "\n";
  triad("mag", c.mag, "uT");
  if (std::isfinite(c.field_strength_uT)) o << "field.strength_uT = " << Fmt(c.field_strength_uT) << "\n";
  if (std::isfinite(c.field_dip_deg)) o << "field.dip_deg = " << Fmt(c.field_dip_deg) << "\n";
  for (const auto& [k, v] : c.quality) o << "quality." << k << " = " << v << "\n";
  return o.str();
}

Calibration ParseCalibration(std::string_view text, const std::string& src) {
  Calibration c;
  std::set<std::string> seen;
  for (const KeyValue& kv : ParseKeyValues(text, src)) {
    const std::string& key = kv.key;
    const std::string_view val = kv.value;
    const std::string kw = kv.where + ": " + key;
    if (!seen.insert(key).second) throw std::invalid_argument(kw + " given twice");
    // Plausible values only: a calibration from any real sensor is far inside these bounds; a
    // file with 1e308 or a 200 deg dip is damaged and would make every sample garbage.
    auto triad = [&](TriadCalibration& t, const std::string& prefix) -> bool {
      const double max_offset = prefix == "gyro" ? 1.0 : prefix == "accel" ? 20.0 : 5000.0;  // rad/s, m/s^2, uT
      const char* unit = prefix == "gyro" ? " rad/s" : prefix == "accel" ? " m/s^2" : " uT";
      if (key == prefix + ".lsb") {
        t.lsb = Numbers(val, 1, kw)[0];
        if (!(t.lsb > 0 && t.lsb <= 100)) throw std::invalid_argument(kw + " must be in (0, 100]");
      } else if (key == prefix + ".offset") {
        const auto v = Numbers(val, 3, kw);
        for (double x : v)
          if (!(std::fabs(x) <= max_offset))
            throw std::invalid_argument(kw + ": " + Fmt(x) + " is beyond any sensor's offset (|offset| <= " +
                                        Fmt(max_offset) + unit + ")");
        t.offset = {v[0], v[1], v[2]};
      } else if (key == prefix + ".matrix") {
        const auto v = Numbers(val, 9, kw);
        for (double x : v)
          if (!(std::fabs(x) <= 10)) throw std::invalid_argument(kw + ": entry " + Fmt(x) + " is not a correction (|entry| <= 10)");
        for (int i = 0; i < 9; ++i) t.matrix.m[i / 3][i % 3] = v[i];
        if (std::fabs(Determinant(t.matrix)) < 1e-3) throw std::invalid_argument(kw + " is singular (|det| < 0.001)");
      } else {
        return false;
      }
      return true;
    };
    if (key == "format") {
      if (val != "mocap-calibration-1")
        throw std::invalid_argument(kw + ": unknown format '" + std::string(val) + "'");
    } else if (key == "sensor_id") {
      c.sensor_id = std::string(val);
    } else if (key == "source") {
      if (val != "six-position" && val != "factory")
        throw std::invalid_argument(kw + ": '" + std::string(val) + "' is not six-position or factory");
      c.source = std::string(val);
    } else if (key == "mag.present") {
      if (val != "true" && val != "false") throw std::invalid_argument(kw + " must be true or false");
      c.mag_present = val == "true";
    } else if (key == "field.strength_uT") {
      c.field_strength_uT = Numbers(val, 1, kw)[0];
      if (!(c.field_strength_uT >= 1 && c.field_strength_uT <= 1000)) throw std::invalid_argument(kw + " must be in 1..1000 uT");
    } else if (key == "field.dip_deg") {
      c.field_dip_deg = Numbers(val, 1, kw)[0];
      if (!(c.field_dip_deg >= -90 && c.field_dip_deg <= 90)) throw std::invalid_argument(kw + " must be in -90..90 deg");
    } else if (key.rfind("quality.", 0) == 0) {
      c.quality[key.substr(8)] = std::string(val);
    } else if (!triad(c.gyro, "gyro") && !triad(c.accel, "accel") && !triad(c.mag, "mag")) {
      throw std::invalid_argument(kw + ": unknown key");
    }
  }
  // A factory-calibrated device has no count scale: its lsb keys may be left out.
  const bool factory = c.source == "factory";
  for (const char* k : {"format", "gyro.lsb", "accel.lsb"})
    if (!seen.count(k) && !(factory && std::string(k) != "format")) throw std::invalid_argument(src + ": missing key " + k);
  if (c.mag_present && !factory && !seen.count("mag.lsb")) throw std::invalid_argument(src + ": missing key mag.lsb");
  return c;
}

}  // namespace mocap::sensor
