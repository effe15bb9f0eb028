#pragma once
// Cameras for the avatar renderer (pure maths). World W is the site frame: NED (x north, y east,
// z down), metres. The perspective camera frame C: x right, y down, z forward (OpenCV's), so a point
// projects to u = fx x/z + cx, v = fy y/z + cy. The map view is an orthographic top-down view
// (north up, east right).
#include <optional>
#include <vector>

#include "mocap/common/quat.h"

namespace mocap::render {

struct Pixel {
  double u = 0, v = 0;  // pixel coordinates (column, row)
  double depth = 0;     // camera z, m (perspective) or 0 (map)
};

class PerspectiveCamera {
 public:
  /// A camera at eye_W looking at target_W, with W's up (-z) as up, vertical field of view vfov_deg.
  /// Throws std::invalid_argument when eye == target or the view is straight up or down.
  static PerspectiveCamera LookAt(Vec3 eye_W, Vec3 target_W, int width, int height, double vfov_deg);

  Vec3 ToCamera(Vec3 p_W) const;
  /// Empty when the point is behind the near plane (or not finite).
  std::optional<Pixel> Project(Vec3 p_W) const;
  /// Clips the segment a-b (camera frame) to z >= near; false when it lies wholly behind.
  bool ClipToNear(Vec3* a_C, Vec3* b_C) const;
  Pixel ProjectCamera(Vec3 p_C) const { return {fx_ * p_C.x / p_C.z + cx_, fy_ * p_C.y / p_C.z + cy_, p_C.z}; }
  /// Pixels per metre at depth z.
  double Scale(double depth) const { return fy_ / depth; }
  int width() const { return width_; }
  int height() const { return height_; }
  Vec3 eye() const { return eye_; }
  double near() const { return near_; }

 private:
  Vec3 eye_;
  Vec3 rows_[3];  // R_CW as rows: camera axes x, y, z in W
  double fx_ = 1, fy_ = 1, cx_ = 0, cy_ = 0, near_ = 0.05;
  int width_ = 0, height_ = 0;
};

class MapView {
 public:
  /// metres_per_pixel > 0; centre in W (north, east).
  MapView(double centre_n, double centre_e, double metres_per_pixel, int width, int height);
  /// The view that fits every point (north, east) with a margin fraction on each side; at least
  /// min_extent_m across.
  static MapView Fit(const std::vector<Vec3>& points_W, int width, int height, double margin, double min_extent_m);
  Pixel Project(Vec3 p_W) const {
    return {width_ / 2.0 + (p_W.y - ce_) / mpp_, height_ / 2.0 - (p_W.x - cn_) / mpp_, 0};
  }
  double metres_per_pixel() const { return mpp_; }
  double centre_n() const { return cn_; }
  double centre_e() const { return ce_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  double cn_, ce_, mpp_;
  int width_, height_;
};

}  // namespace mocap::render
