#include "mocap/positioning/uwb.h"
#include "mocap/common/number.h"

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace mocap::positioning {

const char* UwbResultName(UwbResult r) {
  switch (r) {
    case UwbResult::kPosition: return "position";
    case UwbResult::kRangesOnly: return "ranges only";
    case UwbResult::kIgnored: return "ignored";
    case UwbResult::kMalformed: return "malformed";
  }
  return "?";
}

namespace {

std::vector<std::string_view> SplitCsv(std::string_view s) {
  std::vector<std::string_view> f;
  size_t start = 0;
  while (true) {
    const size_t c = s.find(',', start);
    f.push_back(s.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
    if (c == std::string_view::npos) break;
    start = c + 1;
  }
  return f;
}

bool Number(std::string_view s, double* v) {
  return s.size() <= 32 && ParseNumber(s, v);
}

bool Integer(std::string_view s, int* v) {
  double d;
  if (!Number(s, &d) || d != std::floor(d) || std::fabs(d) > 1e6) return false;
  *v = static_cast<int>(d);
  return true;
}

// "POS,x,y,z,qf" starting at field i.
bool Pos(const std::vector<std::string_view>& f, size_t i, UwbPosition* out) {
  if (f.size() != i + 5) return false;
  double x, y, z;
  int qf;
  if (!Number(f[i + 1], &x) || !Number(f[i + 2], &y) || !Number(f[i + 3], &z) || !Integer(f[i + 4], &qf)) return false;
  if (qf < 0 || qf > 100) return false;
  out->p_A = {x, y, z};
  out->quality = qf;
  return true;
}

}  // namespace

UwbResult ParseUwbLine(std::string_view line, UwbPosition* out) {
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n' || line.back() == ' ')) line.remove_suffix(1);
  while (!line.empty() && line.front() == ' ') line.remove_prefix(1);
  if (line.empty()) return UwbResult::kIgnored;
  const auto f = SplitCsv(line);
  if (f[0] == "POS") {
    out->anchors = -1;
    return Pos(f, 0, out) ? UwbResult::kPosition : UwbResult::kMalformed;
  }
  if (f[0] != "DIST") return UwbResult::kIgnored;  // "dwm> ", "lec" echo, banners
  int n;
  if (f.size() < 2 || !Integer(f[1], &n) || n < 0 || n > 32) return UwbResult::kMalformed;
  const size_t end_of_anchors = 2 + 6 * static_cast<size_t>(n);
  if (f.size() < end_of_anchors) return UwbResult::kMalformed;
  for (int a = 0; a < n; ++a) {
    const size_t i = 2 + 6 * static_cast<size_t>(a);
    double v;
    if (f[i].substr(0, 2) != "AN") return UwbResult::kMalformed;
    for (size_t k = 2; k < 6; ++k)
      if (!Number(f[i + k], &v)) return UwbResult::kMalformed;
  }
  if (f.size() == end_of_anchors) return UwbResult::kRangesOnly;
  if (f[end_of_anchors] != "POS" || !Pos(f, end_of_anchors, out)) return UwbResult::kMalformed;
  out->anchors = n;
  return UwbResult::kPosition;
}

Vec3 AnchorTransform::ToSite(Vec3 p) const {
  const double h = heading_deg * M_PI / 180, c = std::cos(h), s = std::sin(h);
  // x_A points along heading h; y_A (left of x, z up) along h - 90 deg.
  return {origin_W.x + c * p.x + s * p.y, origin_W.y + s * p.x - c * p.y, origin_W.z - p.z};
}

Vec3 AnchorTransform::FromSite(Vec3 w) const {
  const double h = heading_deg * M_PI / 180, c = std::cos(h), s = std::sin(h);
  const double n = w.x - origin_W.x, e = w.y - origin_W.y;
  return {c * n + s * e, s * n - c * e, -(w.z - origin_W.z)};
}

}  // namespace mocap::positioning
