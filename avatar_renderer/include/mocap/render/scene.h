#pragma once
// Drawing the positioned avatars of many wearers into a cv::Mat (pure: no I/O, no clock, no LCM).
// A wearer is its segments' inboard and outboard points in W (NED, m), per-segment states and a
// root; missing or NaN parts are skipped, never drawn as garbage.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mocap/common/quat.h"
#include "mocap/render/camera.h"

namespace mocap::render {

constexpr int kSegments = 15;

enum class SegmentLook : int8_t { kTracked, kUntracked, kStale, kMissing };

struct Avatar {
  std::string name;
  cv::Scalar color{200, 120, 40};  // BGR
  Vec3 inboard[kSegments], outboard[kSegments];
  SegmentLook look[kSegments] = {};
  bool stale = false;              // the whole wearer is silent: drawn grey
  bool has_root = false;
  Vec3 root;
  std::string badge;               // short status text, e.g. "RTK  15/15"
  cv::Scalar badge_color{60, 160, 60};
  std::vector<Vec3> trail;         // recent root positions, oldest first
};

/// The default palette colour of wearer i.
cv::Scalar WearerColor(int i);

struct SceneOptions {
  double ground_down = 0;     // the ground plane z (NED, m)
  double grid_step = 1;       // m
  double grid_extent = 20;    // m, each side of the grid centre
  Vec3 grid_centre;           // snapped to grid_step
  std::string clock;          // drawn top-left when not empty
  std::string title;          // drawn top-centre when not empty
  bool shadows = true;
  bool furniture = true;      // north arrow and scale bar
};

/// Perspective view: ground grid, shadows, figures in depth order (far first), labels, badges,
/// north arrow, scale bar, clock. Returns the number of avatars at least partly visible.
int DrawPerspective(cv::Mat* image, const PerspectiveCamera& camera, const std::vector<Avatar>& avatars,
                    const SceneOptions& options);

/// Top-down map: grid with a round step, trails, each wearer as a coloured marker with its name,
/// figures drawn to scale where a wearer is larger than `figure_min_px` pixels, north arrow and
/// scale bar. Returns the number of avatars drawn.
/// When the figures are markers (the site is too large), up to `max_insets` wearers also get a
/// zoomed inset: a small perspective view of that wearer along the bottom edge, joined to its marker
/// by a leader line, so that a person can still see the postures.
int DrawMap(cv::Mat* image, const MapView& view, const std::vector<Avatar>& avatars, const SceneOptions& options,
            double figure_min_px = 25, int max_insets = 6);

}  // namespace mocap::render
