#include "mocap/sensor/xsens_export.h"

#include <cmath>
#include <map>
#include <stdexcept>

#include "mocap/common/number.h"

namespace mocap::sensor {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view line, char d) {
  std::vector<std::string_view> out;
  size_t at = 0;
  while (true) {
    const size_t e = line.find(d, at);
    out.push_back(line.substr(at, e == std::string_view::npos ? std::string_view::npos : e - at));
    if (e == std::string_view::npos) break;
    at = e + 1;
  }
  return out;
}

double Cell(const std::vector<std::string_view>& f, int i) {
  if (i < 0 || i >= static_cast<int>(f.size())) return NAN;
  const std::string_view v = Trim(f[static_cast<size_t>(i)]);
  double x = NAN;
  if (v.empty() || !ParseNumber(v, &x, NonFinite::kAccept)) return NAN;
  return x;
}

}  // namespace

XsensExport ParseXsensExport(std::string_view text, const std::string& name, double default_rate_hz) {
  XsensExport x;
  x.rate_hz = default_rate_hz;
  // The device id from the file name: ..._00B42D4B.txt
  {
    const size_t slash = name.find_last_of('/');
    std::string base = name.substr(slash == std::string::npos ? 0 : slash + 1);
    const size_t dot = base.find_last_of('.');
    if (dot != std::string::npos) base = base.substr(0, dot);
    const size_t us = base.find_last_of('_');
    if (us != std::string::npos && base.size() - us - 1 == 8) x.device_id = base.substr(us + 1);
  }
  std::map<std::string, int> col;
  char delim = '\t';
  bool have_header = false;
  int64_t line_no = 0, last_packet = -1, packet_base = 0, fine_base = 0, last_fine = -1;
  size_t at = 0;
  while (at <= text.size()) {
    const size_t nl = text.find('\n', at);
    std::string_view line = text.substr(at, nl == std::string_view::npos ? std::string_view::npos : nl - at);
    at = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    if (line.rfind("//", 0) == 0) {
      const std::string_view h = Trim(line.substr(2));
      auto value = [&](std::string_view key) -> std::optional<std::string_view> {
        if (h.rfind(key, 0) != 0) return std::nullopt;
        return Trim(h.substr(key.size()));
      };
      if (auto v = value("Update Rate:")) {
        std::string r(*v);
        if (r.size() > 2 && r.compare(r.size() - 2, 2, "Hz") == 0) r.resize(r.size() - 2);
        double hz = 0;
        if (ParseNumber(Trim(r), &hz) && hz > 0 && hz <= 10000) x.rate_hz = hz;
      } else if (auto v = value("DeviceId:")) {
        x.device_id = std::string(*v);
      } else if (auto v = value("Coordinate system:")) {
        x.frame = std::string(*v);
      }
      continue;
    }
    if (!have_header) {
      for (char d : {'\t', ',', ';', ' '})
        if (line.find(d) != std::string_view::npos) {
          delim = d;
          break;
        }
      const auto f = Split(line, delim);
      for (size_t i = 0; i < f.size(); ++i) col[std::string(Trim(f[i]))] = static_cast<int>(i);
      if (!col.count("Acc_X") || !col.count("Gyr_X"))
        throw std::invalid_argument(name + ":" + std::to_string(line_no) +
                                    ": not an Xsens export (no header row with Acc_X and Gyr_X columns)");
      have_header = true;
      x.has_mag = col.count("Mag_X") > 0;
      x.has_orientation = col.count("Quat_q0") || col.count("Mat[1][1]") || col.count("Roll");
      continue;
    }
    auto c = [&](const char* k) { const auto it = col.find(k); return it == col.end() ? -1 : it->second; };
    const auto f = Split(line, delim);
    XsensSample s;
    s.accel = {Cell(f, c("Acc_X")), Cell(f, c("Acc_Y")), Cell(f, c("Acc_Z"))};
    s.gyro = {Cell(f, c("Gyr_X")), Cell(f, c("Gyr_Y")), Cell(f, c("Gyr_Z"))};
    const double packet = Cell(f, c("PacketCounter"));
    if (!IsFinite(s.accel) || !IsFinite(s.gyro) || !std::isfinite(packet) || packet < 0 || packet > 65535) {
      ++x.rows_malformed;
      continue;
    }
    // PacketCounter: 16 bits, unwrapped; gaps are lost packets.
    const int64_t p16 = static_cast<int64_t>(packet);
    if (last_packet >= 0 && p16 + packet_base < last_packet) packet_base += 65536;
    s.packet = p16 + packet_base;
    if (last_packet >= 0 && s.packet > last_packet + 1) x.packets_lost += s.packet - last_packet - 1;
    if (last_packet >= 0 && s.packet <= last_packet) {  // a repeated row
      ++x.rows_malformed;
      continue;
    }
    last_packet = s.packet;
    // Time: SampleTimeFine (10 kHz, 32 bits) when the column has a value, else the counter.
    const double fine = Cell(f, c("SampleTimeFine"));
    if (std::isfinite(fine) && fine >= 0 && fine < 4294967296.0) {
      const int64_t f32 = static_cast<int64_t>(fine);
      if (last_fine >= 0 && f32 + fine_base < last_fine) fine_base += int64_t{1} << 32;
      last_fine = f32 + fine_base;
      s.t_us = last_fine * 100;
    } else {
      s.t_us = static_cast<int64_t>(std::llround(1e6 * static_cast<double>(s.packet) / x.rate_hz));
    }
    const Vec3 m{Cell(f, c("Mag_X")), Cell(f, c("Mag_Y")), Cell(f, c("Mag_Z"))};
    if (IsFinite(m)) s.mag = m;
    if (c("Quat_q0") >= 0) {
      const Quat q{Cell(f, c("Quat_q0")), Cell(f, c("Quat_q1")), Cell(f, c("Quat_q2")), Cell(f, c("Quat_q3"))};
      if (IsFinite(q) && Norm(q) > 0.5 && Norm(q) < 2) s.q_es = Normalized(q);
    } else if (c("Mat[1][1]") >= 0) {
      Mat3 R;
      bool ok = true;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          const std::string k = "Mat[" + std::to_string(i + 1) + "][" + std::to_string(j + 1) + "]";
          R.m[i][j] = Cell(f, c(k.c_str()));
          ok = ok && std::isfinite(R.m[i][j]) && std::fabs(R.m[i][j]) <= 1.001;
        }
      // A rotation: det 1 (a rounded export is within 1e-3).
      if (ok && std::fabs(Determinant(R) - 1) < 1e-3) s.q_es = Normalized(FromRotationMatrix(R));
    } else if (c("Roll") >= 0) {
      const double r = Cell(f, c("Roll")), p = Cell(f, c("Pitch")), y = Cell(f, c("Yaw"));
      if (std::fabs(r) <= 360 && std::fabs(p) <= 360 && std::fabs(y) <= 360)
        s.q_es = Normalized(FromEulerZYX({y * M_PI / 180, p * M_PI / 180, r * M_PI / 180}));
    }
    if (s.q_es && !(IsFinite(*s.q_es) && std::fabs(Norm(*s.q_es) - 1) < 1e-9)) s.q_es.reset();
    x.samples.push_back(s);
  }
  if (!have_header) throw std::invalid_argument(name + ": not an Xsens export (no header row)");
  return x;
}

}  // namespace mocap::sensor
