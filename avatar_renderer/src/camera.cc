#include "mocap/render/camera.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace mocap::render {

namespace {
Vec3 Scaled(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
bool Finite(Vec3 a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }
}  // namespace

PerspectiveCamera PerspectiveCamera::LookAt(Vec3 eye, Vec3 target, int width, int height, double vfov_deg) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("camera: image size must be positive");
  if (!(vfov_deg > 1 && vfov_deg < 170)) throw std::invalid_argument("camera: vfov must be in (1, 170) degrees");
  const Vec3 d{target.x - eye.x, target.y - eye.y, target.z - eye.z};
  const double n = Norm(d);
  if (!(n > 1e-9)) throw std::invalid_argument("camera: eye and target coincide");
  const Vec3 z = Scaled(d, 1 / n);
  const Vec3 up{0, 0, -1};
  Vec3 x = Cross(z, up);  // right: forward x up (NED is right-handed; with z down that gives right)
  const double nx = Norm(x);
  if (nx < 1e-6) throw std::invalid_argument("camera: looking straight up or down (use the map view)");
  x = Scaled(x, 1 / nx);
  const Vec3 y = Cross(z, x);  // down in the image
  PerspectiveCamera c;
  c.eye_ = eye;
  c.rows_[0] = x;
  c.rows_[1] = y;
  c.rows_[2] = z;
  c.fy_ = height / 2.0 / std::tan(vfov_deg * M_PI / 360);
  c.fx_ = c.fy_;
  c.cx_ = width / 2.0;
  c.cy_ = height / 2.0;
  c.width_ = width;
  c.height_ = height;
  return c;
}

Vec3 PerspectiveCamera::ToCamera(Vec3 p) const {
  const Vec3 d{p.x - eye_.x, p.y - eye_.y, p.z - eye_.z};
  return {Dot(rows_[0], d), Dot(rows_[1], d), Dot(rows_[2], d)};
}

std::optional<Pixel> PerspectiveCamera::Project(Vec3 p) const {
  if (!Finite(p)) return std::nullopt;
  const Vec3 c = ToCamera(p);
  if (c.z < near_) return std::nullopt;
  return ProjectCamera(c);
}

bool PerspectiveCamera::ClipToNear(Vec3* a, Vec3* b) const {
  if (!Finite(*a) || !Finite(*b)) return false;
  if (a->z < near_ && b->z < near_) return false;
  if (a->z >= near_ && b->z >= near_) return true;
  Vec3* behind = a->z < near_ ? a : b;
  const Vec3& front = a->z < near_ ? *b : *a;
  const double t = (near_ - behind->z) / (front.z - behind->z);
  *behind = {behind->x + t * (front.x - behind->x), behind->y + t * (front.y - behind->y), near_};
  return true;
}

MapView::MapView(double cn, double ce, double mpp, int width, int height)
    : cn_(cn), ce_(ce), mpp_(mpp), width_(width), height_(height) {
  if (!(mpp > 0) || !std::isfinite(cn) || !std::isfinite(ce)) throw std::invalid_argument("map view: bad centre or scale");
}

MapView MapView::Fit(const std::vector<Vec3>& pts, int width, int height, double margin, double min_extent) {
  double n0 = 1e300, n1 = -1e300, e0 = 1e300, e1 = -1e300;
  for (const Vec3& p : pts) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    n0 = std::min(n0, p.x), n1 = std::max(n1, p.x), e0 = std::min(e0, p.y), e1 = std::max(e1, p.y);
  }
  if (n0 > n1) n0 = n1 = e0 = e1 = 0;
  const double cn = (n0 + n1) / 2, ce = (e0 + e1) / 2;
  const double span_n = std::max(n1 - n0, min_extent), span_e = std::max(e1 - e0, min_extent);
  const double usable = 1 - 2 * margin;
  const double mpp = std::max(span_n / (height * usable), span_e / (width * usable));
  return MapView(cn, ce, mpp, width, height);
}

}  // namespace mocap::render
