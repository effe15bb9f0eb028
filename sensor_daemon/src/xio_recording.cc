#include "mocap/sensor/xio_recording.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "mocap/common/csv.h"
#include "mocap/sensor/device_clock.h"
#include "mocap/common/units.h"

namespace mocap::sensor {
namespace {


struct Rows {
  std::vector<int64_t> t;
  std::vector<std::vector<double>> v;
  int64_t malformed = 0;
};

// A CSV whose header starts with "Timestamp (us)" and has `n` value columns.
Rows ReadCsv(std::string_view text, size_t n, const std::string& file, const char* first_value_column) {
  Rows r;
  size_t at = 0;
  int64_t line_no = 0, last_t = INT64_MIN;
  bool header = false;
  while (at < text.size()) {
    const size_t nl = text.find('\n', at);
    std::string_view line = text.substr(at, nl == std::string_view::npos ? std::string_view::npos : nl - at);
    at = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    if (!header) {
      if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.remove_prefix(3);
      if (line.rfind("Timestamp (us),", 0) != 0 || line.find(first_value_column) == std::string_view::npos)
        throw std::invalid_argument(file + ":" + std::to_string(line_no) + ": not an x-IMU3 GUI file (want a header " +
                                    "'Timestamp (us)," + first_value_column + ",...')");
      header = true;
      continue;
    }
    std::vector<double> f(n + 1);
    std::string err;
    if (!csv::ParseNumbers(line, static_cast<int>(n + 1), f.data(), &err) || !(f[0] >= 0 && f[0] < 9e15)) {
      ++r.malformed;
      continue;
    }
    bool finite = true;
    for (double x : f) finite = finite && std::isfinite(x);
    const int64_t t = static_cast<int64_t>(f[0]);
    if (!finite || t <= last_t) {
      ++r.malformed;
      continue;
    }
    last_t = t;
    r.t.push_back(t);
    r.v.emplace_back(f.begin() + 1, f.end());
  }
  if (!header) throw std::invalid_argument(file + ": empty (no header)");
  return r;
}

double MedianInterval(const std::vector<int64_t>& t) {
  if (t.size() < 2) return 0;
  std::vector<int64_t> d;
  for (size_t i = 1; i < t.size(); ++i) d.push_back(t[i] - t[i - 1]);
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return static_cast<double>(d[d.size() / 2]);
}

}  // namespace

XioRecording ParseXioRecording(std::string_view inertial, std::string_view magnetometer, std::string_view quaternion,
                               const std::string& name) {
  XioRecording out;
  const Rows in = ReadCsv(inertial, 6, name + "/Inertial.csv", "Gyroscope X (deg/s)");
  const Rows mag = magnetometer.empty() ? Rows{} : ReadCsv(magnetometer, 3, name + "/Magnetometer.csv", "X (a.u.)");
  Rows quat;
  if (!quaternion.empty()) quat = ReadCsv(quaternion, 4, name + "/Quaternion.csv", "W");
  out.rows_malformed = in.malformed + mag.malformed + quat.malformed;
  out.mag_samples = static_cast<int64_t>(mag.t.size());
  const double dt = MedianInterval(in.t), dm = MedianInterval(mag.t);
  out.inertial_rate_hz = dt > 0 ? 1e6 / dt : 0;
  out.mag_rate_hz = dm > 0 ? 1e6 / dm : 0;
  for (size_t i = 1; i < in.t.size(); ++i)
    if (dt > 0 && static_cast<double>(in.t[i] - in.t[i - 1]) > 1.5 * dt) ++out.inertial_gaps;
  std::map<int64_t, Quat> q_at;
  for (size_t i = 0; i < quat.t.size(); ++i) {
    const Quat q{quat.v[i][0], quat.v[i][1], quat.v[i][2], quat.v[i][3]};
    if (Norm(q) > 0.5 && Norm(q) < 2) q_at[quat.t[i]] = Normalized(q);
  }
  // The magnetometer interpolated to the inertial times (a recording: every sample is there).
  MagResampler::Params p;
  p.max_latency_us = INT64_MAX / 4;
  p.max_age_us = 0;  // no carry beyond the last field: a recording interpolates or has none
  MagResampler res(p);
  size_t m = 0;
  auto push_mags_until = [&](int64_t t) {
    while (m < mag.t.size() && mag.t[m] <= t) {
      res.AddMag(mag.t[m], {mag.v[m][0], mag.v[m][1], mag.v[m][2]});
      ++m;
    }
  };
  auto emit = [&](const std::vector<MagResampler::Out>& done) {
    for (const auto& o : done) {
      XioSample s;
      s.t_us = o.t_us;
      s.gyro = o.gyro;
      s.accel = o.accel;
      s.mag = o.mag;
      const auto q = q_at.find(o.t_us);
      if (q != q_at.end()) s.q_ahrs = q->second;
      out.samples.push_back(s);
    }
  };
  for (size_t i = 0; i < in.t.size(); ++i) {
    push_mags_until(in.t[i]);
    if (m < mag.t.size()) {  // and the first one after it: the sample is bracketed
      res.AddMag(mag.t[m], {mag.v[m][0], mag.v[m][1], mag.v[m][2]});
      ++m;
    }
    const auto& v = in.v[i];
    res.AddInertial(in.t[i], Vec3{v[0], v[1], v[2]} * (M_PI / 180.0), Vec3{v[3], v[4], v[5]} * kGravity);
    emit(res.Take(in.t[i]));
  }
  emit(res.Take(INT64_MAX / 4, true));
  return out;
}

}  // namespace mocap::sensor
