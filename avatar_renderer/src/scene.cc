#include "mocap/render/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace mocap::render {

namespace {

bool Finite(Vec3 a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }
cv::Point P(const Pixel& p) { return {static_cast<int>(std::lround(p.u)), static_cast<int>(std::lround(p.v))}; }
bool Reasonable(const Pixel& p) { return std::fabs(p.u) < 1e5 && std::fabs(p.v) < 1e5; }

cv::Scalar Mix(cv::Scalar a, cv::Scalar b, double t) {
  return {a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t};
}
const cv::Scalar kGrey{150, 150, 150}, kWhite{255, 255, 255}, kBlack{0, 0, 0}, kGround{236, 240, 232};

// Capsule radius by segment, m.
double Radius(int s) {
  static const double r[kSegments] = {0.13, 0.14, 0.10, 0.055, 0.045, 0.04, 0.055, 0.045, 0.04,
                                      0.075, 0.055, 0.045, 0.075, 0.055, 0.045};
  return r[s];
}

cv::Scalar SegmentColor(const Avatar& a, int s) {
  if (a.stale || a.look[s] == SegmentLook::kStale) return kGrey;
  if (a.look[s] == SegmentLook::kUntracked) return Mix(a.color, kWhite, 0.55);
  return a.color;
}

void Text(cv::Mat* img, const std::string& s, cv::Point at, double scale, cv::Scalar color, int thick = 1) {
  cv::putText(*img, s, at + cv::Point(1, 1), cv::FONT_HERSHEY_SIMPLEX, scale, kWhite, thick + 2, cv::LINE_AA);
  cv::putText(*img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, color, thick, cv::LINE_AA);
}

// A shaded capsule between two pixels: dark rim, body, highlight offset towards the top-left light.
// Level of detail: a capsule or head a few pixels wide (a distant figure) is drawn without
// anti-aliasing and without its rim and highlight, which cost most of the time and are invisible
// at that size (100 wearers at 1280x720: see mocap-bench-render).
constexpr double kLodPx = 2.5;

void Capsule(cv::Mat* img, cv::Point a, cv::Point b, double r_px, cv::Scalar c) {
  const int r = std::max(1, static_cast<int>(std::lround(r_px)));
  if (r_px < kLodPx) {
    cv::line(*img, a, b, Mix(c, kBlack, 0.2), 2 * r + 1, cv::LINE_8);
    return;
  }
  cv::line(*img, a, b, Mix(c, kBlack, 0.45), 2 * r + 2, cv::LINE_AA);
  cv::line(*img, a, b, c, 2 * r, cv::LINE_AA);
  if (r >= 3) {
    const cv::Point off(-r / 3, -r / 3);
    cv::line(*img, a + off, b + off, Mix(c, kWhite, 0.45), std::max(1, r * 2 / 3), cv::LINE_AA);
  }
}

void Sphere(cv::Mat* img, cv::Point c, double r_px, cv::Scalar col) {
  const int r = std::max(1, static_cast<int>(std::lround(r_px)));
  if (r_px < kLodPx) {
    cv::circle(*img, c, r + 1, Mix(col, kBlack, 0.2), cv::FILLED, cv::LINE_8);
    return;
  }
  cv::circle(*img, c, r + 1, Mix(col, kBlack, 0.45), cv::FILLED, cv::LINE_AA);
  cv::circle(*img, c, r, col, cv::FILLED, cv::LINE_AA);
  if (r >= 3) cv::circle(*img, c + cv::Point(-r / 3, -r / 3), r / 3, Mix(col, kWhite, 0.6), cv::FILLED, cv::LINE_AA);
}

struct Primitive {
  double depth;
  int avatar, segment;
  bool head;
  cv::Point a, b;
  double r_px;
};

// A round step (1, 2, 5 x 10^k) close to `raw`.
double RoundStep(double raw) {
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

std::string Metres(double m) {
  char b[32];
  if (m >= 1000) std::snprintf(b, sizeof b, "%g km", m / 1000);
  else if (m >= 1) std::snprintf(b, sizeof b, "%g m", m);
  else std::snprintf(b, sizeof b, "%g cm", m * 100);
  return b;
}

void ScaleBar(cv::Mat* img, double px_per_m) {
  if (!(px_per_m > 0) || !std::isfinite(px_per_m)) return;
  const double m = RoundStep(120 / px_per_m);
  const int len = static_cast<int>(std::lround(m * px_per_m));
  const cv::Point o(20, img->rows - 24);
  cv::line(*img, o, o + cv::Point(len, 0), kBlack, 2);
  cv::line(*img, o, o + cv::Point(0, -6), kBlack, 2);
  cv::line(*img, o + cv::Point(len, 0), o + cv::Point(len, -6), kBlack, 2);
  Text(img, Metres(m), o + cv::Point(len + 6, 4), 0.45, kBlack);
}

void NorthArrow(cv::Mat* img, cv::Point c, double angle_rad) {
  // angle: image direction of north, radians from "up", clockwise.
  const cv::Point2d d(std::sin(angle_rad), -std::cos(angle_rad));
  const cv::Point tip = c + cv::Point(static_cast<int>(22 * d.x), static_cast<int>(22 * d.y));
  const cv::Point tail = c - cv::Point(static_cast<int>(16 * d.x), static_cast<int>(16 * d.y));
  cv::circle(*img, c, 27, kWhite, cv::FILLED, cv::LINE_AA);
  cv::circle(*img, c, 27, kGrey, 1, cv::LINE_AA);
  cv::arrowedLine(*img, tail, tip, {30, 30, 200}, 3, cv::LINE_AA, 0, 0.4);
  Text(img, "N", tip + cv::Point(static_cast<int>(10 * d.x) - 5, static_cast<int>(10 * d.y) + 5), 0.45, {30, 30, 200});
}

void Header(cv::Mat* img, const SceneOptions& o) {
  int base = 0, clock_end = 0;
  if (!o.clock.empty()) {
    Text(img, o.clock, {12, 24}, 0.6, kBlack);
    clock_end = 12 + cv::getTextSize(o.clock, cv::FONT_HERSHEY_SIMPLEX, 0.6, 1, &base).width;
  }
  if (!o.title.empty()) {
    const cv::Size s = cv::getTextSize(o.title, cv::FONT_HERSHEY_SIMPLEX, 0.6, 1, &base);
    const int x = (img->cols - s.width) / 2;
    if (x > clock_end + 16) Text(img, o.title, {x, 24}, 0.6, kBlack);
    else Text(img, o.title, {12, 48}, 0.6, kBlack);  // no room beside the clock: below it
  }
}

}  // namespace

cv::Scalar WearerColor(int i) {
  static const cv::Scalar c[] = {{200, 110, 30}, {40, 60, 210}, {40, 160, 40}, {170, 60, 160}, {0, 150, 230},
                                 {150, 150, 20}, {90, 60, 140}, {30, 120, 200}, {120, 120, 230}, {60, 170, 150}};
  return c[static_cast<size_t>(i) % (sizeof c / sizeof c[0])];
}

int DrawPerspective(cv::Mat* img, const PerspectiveCamera& cam, const std::vector<Avatar>& avatars, const SceneOptions& o) {
  if (img->empty() || img->cols != cam.width() || img->rows != cam.height()) *img = cv::Mat(cam.height(), cam.width(), CV_8UC3);
  img->setTo(kGround);
  // Ground grid, clipped to the near plane.
  const double step = o.grid_step > 0 ? o.grid_step : 1;
  const double gn = std::round(o.grid_centre.x / step) * step, ge = std::round(o.grid_centre.y / step) * step;
  const int n = static_cast<int>(std::min(400.0, std::ceil(o.grid_extent / step)));
  for (int i = -n; i <= n; ++i) {
    for (int axis = 0; axis < 2; ++axis) {
      Vec3 a, b;
      if (axis == 0) a = {gn + i * step, ge - n * step, o.ground_down}, b = {gn + i * step, ge + n * step, o.ground_down};
      else a = {gn - n * step, ge + i * step, o.ground_down}, b = {gn + n * step, ge + i * step, o.ground_down};
      Vec3 ac = cam.ToCamera(a), bc = cam.ToCamera(b);
      if (!cam.ClipToNear(&ac, &bc)) continue;
      const Pixel pa = cam.ProjectCamera(ac), pb = cam.ProjectCamera(bc);
      if (!Reasonable(pa) || !Reasonable(pb)) continue;
      cv::line(*img, P(pa), P(pb), i == 0 ? cv::Scalar(170, 180, 165) : cv::Scalar(205, 212, 200), 1, cv::LINE_AA);
    }
  }
  // Trails and shadows on the ground under each wearer (its lowest foot: a wearer whose root is
  // off in height, e.g. by a DGPS vertical error, still has its shadow under its feet).
  for (const Avatar& a : avatars) {
    double own_ground = -1e300;
    for (int s : {11, 14})
      if (a.look[s] != SegmentLook::kMissing && Finite(a.outboard[s])) own_ground = std::max(own_ground, a.outboard[s].z);
    const double ground = own_ground > -1e299 ? own_ground : o.ground_down;
    // The trail as polylines (one call per unbroken run: far cheaper than a line per step).
    std::vector<std::vector<cv::Point>> runs(1);
    for (size_t k = 1; k < a.trail.size(); ++k) {
      Vec3 p = a.trail[k - 1], q = a.trail[k];
      p.z = q.z = ground;
      Vec3 pc = cam.ToCamera(p), qc = cam.ToCamera(q);
      const bool front = pc.z >= cam.near() && qc.z >= cam.near();
      if (!Finite(p) || !Finite(q) || !cam.ClipToNear(&pc, &qc)) {
        if (!runs.back().empty()) runs.emplace_back();
        continue;
      }
      const Pixel pp = cam.ProjectCamera(pc), qp = cam.ProjectCamera(qc);
      if (!Reasonable(pp) || !Reasonable(qp)) continue;
      if (runs.back().empty() || !front) {
        if (!runs.back().empty()) runs.emplace_back();
        runs.back().push_back(P(pp));
      }
      runs.back().push_back(P(qp));
      if (!front) runs.emplace_back();
    }
    for (const auto& r : runs)
      if (r.size() >= 2) cv::polylines(*img, r, false, Mix(a.stale ? kGrey : a.color, kGround, 0.5), 2, cv::LINE_AA);
    if (!o.shadows) continue;
    for (int s = 0; s < kSegments; ++s) {
      if (a.look[s] == SegmentLook::kMissing || !Finite(a.inboard[s]) || !Finite(a.outboard[s])) continue;
      Vec3 p = a.inboard[s], q = a.outboard[s];
      p.z = q.z = ground;
      Vec3 pc = cam.ToCamera(p), qc = cam.ToCamera(q);
      if (!cam.ClipToNear(&pc, &qc)) continue;
      const Pixel pp = cam.ProjectCamera(pc), qp = cam.ProjectCamera(qc);
      if (!Reasonable(pp) || !Reasonable(qp)) continue;
      const double r = Radius(s) * cam.Scale((pc.z + qc.z) / 2);
      cv::line(*img, P(pp), P(qp), {190, 196, 186}, std::max(1, static_cast<int>(std::min(2 * r, 200.0))), cv::LINE_8);
    }
  }
  // Figures: every capsule and the heads sorted far to near.
  std::vector<Primitive> prims;
  std::vector<bool> visible(avatars.size(), false);
  for (size_t ai = 0; ai < avatars.size(); ++ai) {
    const Avatar& a = avatars[ai];
    for (int s = 0; s < kSegments; ++s) {
      if (a.look[s] == SegmentLook::kMissing || !Finite(a.inboard[s]) || !Finite(a.outboard[s])) continue;
      Vec3 pc = cam.ToCamera(a.inboard[s]), qc = cam.ToCamera(a.outboard[s]);
      if (s == 2) {  // the head: a sphere around the middle of the neck-to-crown segment
        const Vec3 mid{(pc.x + qc.x) / 2, (pc.y + qc.y) / 2, (pc.z + qc.z) / 2};
        if (mid.z < cam.near()) continue;
        const Pixel m = cam.ProjectCamera(mid);
        if (!Reasonable(m)) continue;
        prims.push_back({mid.z, static_cast<int>(ai), s, true, P(m), P(m), std::min(Radius(s) * cam.Scale(mid.z), 400.0)});
        visible[ai] = true;
        continue;
      }
      if (!cam.ClipToNear(&pc, &qc)) continue;
      const Pixel pp = cam.ProjectCamera(pc), qp = cam.ProjectCamera(qc);
      if (!Reasonable(pp) || !Reasonable(qp)) continue;
      const double depth = (pc.z + qc.z) / 2;
      prims.push_back({depth, static_cast<int>(ai), s, false, P(pp), P(qp), std::min(Radius(s) * cam.Scale(depth), 400.0)});
      visible[ai] = true;
    }
  }
  std::stable_sort(prims.begin(), prims.end(), [](const Primitive& x, const Primitive& y) { return x.depth > y.depth; });
  for (const Primitive& p : prims) {
    const cv::Scalar c = SegmentColor(avatars[static_cast<size_t>(p.avatar)], p.segment);
    if (p.head) Sphere(img, p.a, p.r_px, c);
    else Capsule(img, p.a, p.b, p.r_px, c);
  }
  // Labels and badges above each head (or root), nearest wearer first; a label that would overlap
  // one already drawn is left out (a crowd stays readable: the near ones are labelled), the stale
  // and disconnected ones still show their grey figure.
  int count = 0;
  struct Label {
    double depth;
    size_t avatar;
    cv::Point at;
  };
  std::vector<Label> labels;
  for (size_t ai = 0; ai < avatars.size(); ++ai) {
    const Avatar& a = avatars[ai];
    count += visible[ai];
    Vec3 top = Finite(a.outboard[2]) ? a.outboard[2] : a.root;
    if (!Finite(top)) continue;
    top.z -= 0.25;
    const Vec3 c = cam.ToCamera(top);
    const auto px = cam.Project(top);
    if (!px || !Reasonable(*px)) continue;
    labels.push_back({c.z, ai, P(*px)});
  }
  std::stable_sort(labels.begin(), labels.end(), [](const Label& x, const Label& y) { return x.depth < y.depth; });
  std::vector<cv::Rect> taken;
  for (const Label& l : labels) {
    const Avatar& a = avatars[l.avatar];
    const cv::Point at = l.at;
    int base = 0;
    const cv::Size ts = cv::getTextSize(a.name, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &base);
    const cv::Rect name_box(at.x - ts.width / 2 - 1, at.y - 4 - ts.height - 1, ts.width + 4, ts.height + base + 3);
    cv::Rect box = name_box, badge_box;
    cv::Size bs;
    if (!a.badge.empty()) {
      bs = cv::getTextSize(a.badge, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
      badge_box = cv::Rect(at.x - bs.width / 2 - 3, at.y - ts.height - bs.height - 14, bs.width + 6, bs.height + 6);
      box |= badge_box;
    }
    bool free = true;
    for (const cv::Rect& t : taken) free &= (t & box).area() == 0;
    if (!free) continue;
    taken.push_back(box);
    Text(img, a.name, at - cv::Point(ts.width / 2, 4), 0.5, a.stale ? kGrey : Mix(a.color, kBlack, 0.3));
    if (!a.badge.empty()) {
      cv::rectangle(*img, badge_box, a.stale ? kGrey : a.badge_color, cv::FILLED);
      cv::putText(*img, a.badge, {badge_box.x + 3, badge_box.y + bs.height + 2}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kWhite, 1,
                  cv::LINE_AA);
    }
  }
  // North arrow: the image direction of a step north on the ground in front of the camera.
  {
    const Vec3 f0 = cam.ToCamera({0, 0, 0}), f1 = cam.ToCamera({1, 0, 0});
    const double dx = f1.x - f0.x, dz = f1.z - f0.z;  // north in the camera's horizontal plane
    if (o.furniture) NorthArrow(img, {img->cols - 40, 60}, std::atan2(dx, dz));
  }
  // Scale bar at the distance of the grid centre.
  const Vec3 gc = cam.ToCamera({gn, ge, o.ground_down});
  if (o.furniture && gc.z > cam.near()) ScaleBar(img, cam.Scale(gc.z));
  Header(img, o);
  return count;
}

int DrawMap(cv::Mat* img, const MapView& v, const std::vector<Avatar>& avatars, const SceneOptions& o, double figure_min_px,
            int max_insets) {
  if (img->empty() || img->cols != v.width() || img->rows != v.height()) *img = cv::Mat(v.height(), v.width(), CV_8UC3);
  img->setTo(kGround);
  const double mpp = v.metres_per_pixel();
  const double step = RoundStep(80 * mpp);
  // Grid lines at multiples of step covering the view.
  const Pixel c0 = v.Project({0, 0, 0});
  const double n_top = (c0.v - 0) * mpp, e_left = (0 - c0.u) * mpp;  // north of the top edge, east of the left edge
  const double n_bottom = n_top - v.height() * mpp, e_right = e_left + v.width() * mpp;
  // Counted, not accumulated: far from the origin n += step may not change n at all.
  const double n0 = std::floor(n_bottom / step) * step, e0 = std::floor(e_left / step) * step;
  for (int i = 0; i <= 500 && (n_top - n_bottom) / step < 500; ++i) {
    const double n = n0 + i * step;
    if (!(n <= n_top)) break;
    const Pixel a = v.Project({n, e_left, 0}), b = v.Project({n, e_right, 0});
    cv::line(*img, P(a), P(b), {205, 212, 200}, 1);
  }
  for (int i = 0; i <= 500 && (e_right - e_left) / step < 500; ++i) {
    const double e = e0 + i * step;
    if (!(e <= e_right)) break;
    const Pixel a = v.Project({n_top, e, 0}), b = v.Project({n_bottom, e, 0});
    cv::line(*img, P(a), P(b), {205, 212, 200}, 1);
  }
  // Zoomed insets when the figures are only markers: which wearers and where (drawn last, on top).
  struct Inset {
    size_t avatar;
    cv::Rect box;
  };
  std::vector<Inset> insets;
  if (1.8 / mpp < figure_min_px && max_insets > 0) {
    const int n = std::min<int>(max_insets, static_cast<int>(avatars.size()));
    const int side = std::min(img->rows / 3, (img->cols - 20) / std::max(n, 1) - 10);
    // Wearers whose markers lie above the band of insets first (their leader lines cross no inset),
    // then any others.
    const int band_top = img->rows - 50 - side;
    std::vector<size_t> order;
    for (int pass = 0; pass < 2; ++pass)
      for (size_t ai = 0; ai < avatars.size(); ++ai) {
        const Avatar& a = avatars[ai];
        if (!a.has_root || !Finite(a.root)) continue;
        const Pixel r = v.Project(a.root);
        if (!Reasonable(r)) continue;
        if ((r.v < band_top - 8) == (pass == 0)) order.push_back(ai);
      }
    for (size_t k = 0; k < order.size() && static_cast<int>(insets.size()) < n && side >= 48; ++k) {
      const cv::Rect box(img->cols - 10 - (n - static_cast<int>(insets.size())) * (side + 10), band_top, side, side);
      if (box.x < 0 || box.y < 0) break;
      insets.push_back({order[k], box});
    }
    // Left to right in the order of the markers, so that the leader lines do not cross.
    std::vector<size_t> chosen;
    for (const Inset& in : insets) chosen.push_back(in.avatar);
    std::sort(chosen.begin(), chosen.end(), [&](size_t x, size_t y) { return v.Project(avatars[x].root).u < v.Project(avatars[y].root).u; });
    for (size_t k = 0; k < insets.size(); ++k) insets[k].avatar = chosen[k];
  }
  // Trails and markers (or figures to scale); labels after, decluttered.
  struct Label {
    size_t avatar;
    cv::Point at;
  };
  std::vector<Label> labels;
  int count = 0;
  for (size_t ai = 0; ai < avatars.size(); ++ai) {
    const Avatar& a = avatars[ai];
    const cv::Scalar col = a.stale ? kGrey : a.color;
    std::vector<std::vector<cv::Point>> runs(1);
    for (const Vec3& t : a.trail) {
      const Pixel p = v.Project(t);
      if (!Finite(t) || !Reasonable(p)) {
        if (!runs.back().empty()) runs.emplace_back();
        continue;
      }
      runs.back().push_back(P(p));
    }
    for (const auto& r : runs)
      if (r.size() >= 2) cv::polylines(*img, r, false, Mix(col, kGround, 0.45), 2, cv::LINE_AA);
    if (!a.has_root || !Finite(a.root)) continue;
    const Pixel r = v.Project(a.root);
    if (!Reasonable(r)) continue;
    ++count;
    const double body_px = 1.8 / mpp;
    if (body_px >= figure_min_px) {  // large enough: the figure seen from above, to scale
      for (int s = 0; s < kSegments; ++s) {
        if (a.look[s] == SegmentLook::kMissing || !Finite(a.inboard[s]) || !Finite(a.outboard[s])) continue;
        const Pixel p = v.Project(a.inboard[s]), q = v.Project(a.outboard[s]);
        if (s == 2) Sphere(img, P(q), Radius(s) / mpp, SegmentColor(a, s));
        else Capsule(img, P(p), P(q), Radius(s) / mpp, SegmentColor(a, s));
      }
    } else {
      cv::circle(*img, P(r), 7, Mix(col, kBlack, 0.4), cv::FILLED, cv::LINE_AA);
      cv::circle(*img, P(r), 5, col, cv::FILLED, cv::LINE_AA);
    }
    const int off = 10 + (body_px >= figure_min_px ? static_cast<int>(0.9 / mpp) : 0);  // beside the figure
    labels.push_back({ai, P(r) + cv::Point(off, 0)});
  }
  // Labels: the inset wearers' first, then in order; one that would overlap a label already drawn
  // or an inset is left out (the marker stays).
  std::vector<cv::Rect> taken;
  for (const Inset& in : insets) taken.push_back(in.box);
  std::stable_partition(labels.begin(), labels.end(), [&](const Label& l) {
    return std::any_of(insets.begin(), insets.end(), [&](const Inset& in) { return in.avatar == l.avatar; });
  });
  for (const Label& l : labels) {
    const Avatar& a = avatars[l.avatar];
    int base = 0;
    const cv::Size ns = cv::getTextSize(a.name, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &base);
    cv::Rect box(l.at.x - 1, l.at.y - 8 - ns.height - 2, ns.width + 4, ns.height + base + 4);
    cv::Size bs;
    if (!a.badge.empty()) {
      bs = cv::getTextSize(a.badge, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
      box |= cv::Rect(l.at.x - 1, l.at.y + 10 - bs.height - 2, bs.width + 4, bs.height + base + 4);
    }
    bool free = true;
    for (const cv::Rect& t : taken) free &= (t & box).area() == 0;
    if (!free) continue;
    taken.push_back(box);
    const cv::Scalar col = a.stale ? kGrey : a.color;
    Text(img, a.name, l.at + cv::Point(0, -8), 0.5, a.stale ? kGrey : Mix(col, kBlack, 0.3));
    if (!a.badge.empty()) Text(img, a.badge, l.at + cv::Point(0, 10), 0.4, a.stale ? kGrey : a.badge_color);
  }
  // The insets on top: a small perspective view of each, then the leader lines to the markers.
  for (const Inset& in : insets) {
    const Avatar& a = avatars[in.avatar];
    const cv::Rect& box = in.box;
    double ground = -1e300;
    for (int s : {11, 14})
      if (Finite(a.outboard[s])) ground = std::max(ground, a.outboard[s].z);
    if (ground < -1e299) ground = a.root.z + 0.95;
    const Vec3 target{a.root.x, a.root.y, ground - 0.9};
    const auto cam = PerspectiveCamera::LookAt({target.x - 3.2, target.y - 2.2, target.z - 1.4}, target, box.width,
                                               box.height, 50);
    cv::Mat inset;
    SceneOptions io;
    io.ground_down = ground;
    io.grid_centre = target;
    io.grid_extent = 4;
    io.furniture = false;
    Avatar one = a;
    one.trail.clear();
    one.badge.clear();
    one.name.clear();
    DrawPerspective(&inset, cam, {one}, io);
    inset.copyTo((*img)(box));
    cv::rectangle(*img, box, a.stale ? kGrey : a.color, 2);
    Text(img, a.name, {box.x + 4, box.y + 16}, 0.45, a.stale ? kGrey : Mix(a.color, kBlack, 0.3));
  }
  for (const Inset& in : insets) {
    const Avatar& a = avatars[in.avatar];
    const Pixel r = v.Project(a.root);
    if (r.v >= in.box.y) continue;  // its marker is under the band: no line into the insets
    cv::line(*img, P(r), {in.box.x + in.box.width / 2, in.box.y}, Mix(a.stale ? kGrey : a.color, kGround, 0.3), 1,
             cv::LINE_AA);
  }
  NorthArrow(img, {img->cols - 40, 60}, 0);
  ScaleBar(img, 1 / mpp);
  Header(img, o);
  return count;
}

}  // namespace mocap::render
