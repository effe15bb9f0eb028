#include "mocap/sensor/ximu3_protocol.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "mocap/common/number.h"

namespace mocap::sensor {
namespace {

constexpr uint8_t kEnd = 0x0A, kEsc = 0xDB, kEscEnd = 0xDC, kEscEsc = 0xDD;

size_t ValueCount(char id) { return id == 'I' ? 6 : id == 'M' ? 3 : id == 'Q' ? 4 : 0; }

bool Fill(char id, int64_t t, const double* v, Ximu3Message* m) {
  for (size_t i = 0; i < ValueCount(id); ++i)
    if (!std::isfinite(v[i])) return false;
  m->t_us = t;
  if (id == 'I') {
    m->kind = Ximu3Message::kInertial;
    m->a = {v[0], v[1], v[2]};
    m->b = {v[3], v[4], v[5]};
  } else if (id == 'M') {
    m->kind = Ximu3Message::kMagnetometer;
    m->a = {v[0], v[1], v[2]};
  } else {
    m->kind = Ximu3Message::kQuaternion;
    m->q = {v[0], v[1], v[2], v[3]};
  }
  return true;
}

}  // namespace

void Ximu3Decoder::Complete(std::vector<Ximu3Message>* out) {
  if (buf_.empty()) return;
  const uint8_t first = static_cast<uint8_t>(buf_[0]);
  Ximu3Message m{};
  if (first < 0x80) {  // ASCII: "X,t,v,v,..."
    std::string line = buf_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const char id = line[0];
    const size_t n = ValueCount(id);
    if (n == 0) {
      ++c_.other;
      return;
    }
    std::vector<std::string> f;
    size_t at = 0;
    while (true) {
      const size_t comma = line.find(',', at);
      f.push_back(line.substr(at, comma == std::string::npos ? std::string::npos : comma - at));
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    int64_t t = 0;
    double v[6] = {0, 0, 0, 0, 0, 0};
    bool ok = f.size() == n + 2 && f[0].size() == 1 && ParseInteger(f[1], &t) && t >= 0;
    for (size_t i = 0; ok && i < n; ++i) ok = ParseNumber(f[i + 2], &v[i]);
    if (!ok || !Fill(id, t, v, &m)) {
      ++c_.malformed;
      return;
    }
  } else {  // binary: unstuff, then id, u64 timestamp, f32 values (little-endian)
    std::string raw;
    for (size_t i = 0; i < buf_.size(); ++i) {
      const uint8_t b = static_cast<uint8_t>(buf_[i]);
      if (b != kEsc) {
        raw.push_back(static_cast<char>(b));
        continue;
      }
      if (++i >= buf_.size()) {
        ++c_.malformed;
        return;
      }
      const uint8_t e = static_cast<uint8_t>(buf_[i]);
      if (e == kEscEnd) raw.push_back(static_cast<char>(kEnd));
      else if (e == kEscEsc) raw.push_back(static_cast<char>(kEsc));
      else {
        ++c_.malformed;
        return;
      }
    }
    const char id = static_cast<char>(first - 0x80);
    const size_t n = ValueCount(id);
    if (n == 0) {
      ++c_.other;
      return;
    }
    if (raw.size() != 1 + 8 + 4 * n) {
      ++c_.malformed;
      return;
    }
    const auto* p = reinterpret_cast<const uint8_t*>(raw.data()) + 1;
    uint64_t t = 0;
    for (int k = 7; k >= 0; --k) t = (t << 8) | p[k];
    double v[6] = {0, 0, 0, 0, 0, 0};
    for (size_t i = 0; i < n; ++i) {
      uint32_t u = 0;
      for (int k = 3; k >= 0; --k) u = (u << 8) | p[8 + 4 * i + static_cast<size_t>(k)];
      float f;
      std::memcpy(&f, &u, 4);
      v[i] = f;
    }
    if (t > static_cast<uint64_t>(INT64_MAX) || !Fill(id, static_cast<int64_t>(t), v, &m)) {
      ++c_.malformed;
      return;
    }
    m.binary = true;
  }
  ++c_.messages;
  out->push_back(m);
}

std::vector<Ximu3Message> Ximu3Decoder::Feed(const uint8_t* data, size_t n) {
  std::vector<Ximu3Message> out;
  c_.bytes += static_cast<int64_t>(n);
  for (size_t i = 0; i < n; ++i) {
    if (data[i] == kEnd) {
      if (overlong_) ++c_.malformed;
      else Complete(&out);
      buf_.clear();
      overlong_ = false;
      continue;
    }
    if (overlong_) continue;
    if (buf_.size() >= kMaxMessage) {  // no line feed for 1 KiB: garbage; wait for the next one
      overlong_ = true;
      buf_.clear();
      continue;
    }
    buf_.push_back(static_cast<char>(data[i]));
  }
  return out;
}

std::string EncodeXimu3Binary(const Ximu3Message& m) {
  const char id = m.kind == Ximu3Message::kInertial ? 'I' : m.kind == Ximu3Message::kMagnetometer ? 'M' : 'Q';
  std::vector<float> v;
  if (m.kind == Ximu3Message::kInertial) v = {float(m.a.x), float(m.a.y), float(m.a.z), float(m.b.x), float(m.b.y), float(m.b.z)};
  else if (m.kind == Ximu3Message::kMagnetometer) v = {float(m.a.x), float(m.a.y), float(m.a.z)};
  else v = {float(m.q.w), float(m.q.x), float(m.q.y), float(m.q.z)};
  std::string raw(1, static_cast<char>(0x80 + id));
  for (int k = 0; k < 8; ++k) raw.push_back(static_cast<char>((static_cast<uint64_t>(m.t_us) >> (8 * k)) & 0xFF));
  for (float f : v) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    for (int k = 0; k < 4; ++k) raw.push_back(static_cast<char>((u >> (8 * k)) & 0xFF));
  }
  std::string out;
  for (char ch : raw) {
    const uint8_t b = static_cast<uint8_t>(ch);
    if (b == kEnd) out += {static_cast<char>(kEsc), static_cast<char>(kEscEnd)};
    else if (b == kEsc) out += {static_cast<char>(kEsc), static_cast<char>(kEscEsc)};
    else out.push_back(ch);
  }
  out.push_back(static_cast<char>(kEnd));
  return out;
}

std::string EncodeXimu3Ascii(const Ximu3Message& m) {
  char b[256];
  if (m.kind == Ximu3Message::kInertial)
    std::snprintf(b, sizeof b, "I,%lld,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\r\n", static_cast<long long>(m.t_us), m.a.x, m.a.y,
                  m.a.z, m.b.x, m.b.y, m.b.z);
  else if (m.kind == Ximu3Message::kMagnetometer)
    std::snprintf(b, sizeof b, "M,%lld,%.6f,%.6f,%.6f\r\n", static_cast<long long>(m.t_us), m.a.x, m.a.y, m.a.z);
  else
    std::snprintf(b, sizeof b, "Q,%lld,%.6f,%.6f,%.6f,%.6f\r\n", static_cast<long long>(m.t_us), m.q.w, m.q.x, m.q.y, m.q.z);
  return b;
}

}  // namespace mocap::sensor
