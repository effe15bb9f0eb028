// The renderer's maths (projection against hand-computed points, near-plane clipping, the map fit),
// degenerate inputs (NaN, missing segments, no root, empty scenes), depth order, and a golden image
// with a tolerance (the actual image is saved next to the build on failure).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <opencv2/imgcodecs.hpp>

#include "mocap/body/body_model.h"
#include "mocap/render/camera.h"
#include "mocap/render/scene.h"

namespace mocap::render {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(Camera, ProjectsHandComputedPoints) {
  // At 1 m height looking north, 90 deg vertical field of view on 800x600: f = 300 px.
  const auto c = PerspectiveCamera::LookAt({0, 0, -1}, {10, 0, -1}, 800, 600, 90);
  auto p = c.Project({10, 0, -1});
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->u, 400, 1e-9);
  EXPECT_NEAR(p->v, 300, 1e-9);
  EXPECT_NEAR(p->depth, 10, 1e-12);
  p = c.Project({10, 2, -1});  // 2 m east at 10 m: right by f * 0.2 = 60 px
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->u, 460, 1e-9);
  EXPECT_NEAR(p->v, 300, 1e-9);
  p = c.Project({5, 0, 0});  // 1 m below the eye at 5 m: down by 60 px
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->u, 400, 1e-9);
  EXPECT_NEAR(p->v, 360, 1e-9);
  EXPECT_FALSE(c.Project({-5, 0, -1}));          // behind
  EXPECT_FALSE(c.Project({kNaN, 0, -1}));        // NaN
  EXPECT_NEAR(c.Scale(10), 30, 1e-9);            // px per metre at 10 m
  // Looking east from the origin: north is to the left.
  const auto e = PerspectiveCamera::LookAt({0, 0, -1}, {0, 10, -1}, 800, 600, 90);
  EXPECT_NEAR(e.Project({1, 10, -1})->u, 400 - 30, 1e-9);
  EXPECT_THROW(PerspectiveCamera::LookAt({0, 0, -5}, {0, 0, 0}, 800, 600, 60), std::invalid_argument);  // straight down
  EXPECT_THROW(PerspectiveCamera::LookAt({1, 1, 1}, {1, 1, 1}, 800, 600, 60), std::invalid_argument);
}

TEST(Camera, ClipsSegmentsAtTheNearPlane) {
  const auto c = PerspectiveCamera::LookAt({0, 0, 0}, {1, 0, 0}, 640, 480, 60);
  Vec3 a = c.ToCamera({-2, 0, 0}), b = c.ToCamera({2, 1, 0});  // from behind to in front
  ASSERT_TRUE(c.ClipToNear(&a, &b));
  EXPECT_NEAR(a.z, c.near(), 1e-12);
  EXPECT_NEAR(a.x, (c.near() + 2) / 4 * 1, 1e-12);  // interpolated along the segment
  Vec3 d = c.ToCamera({-2, 0, 0}), e = c.ToCamera({-1, 0, 0});
  EXPECT_FALSE(c.ClipToNear(&d, &e));
}

TEST(MapView, FitsEveryPointAndKeepsNorthUp) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {5000, 200, 0}, {-300, 8000, 0}, {kNaN, 0, 0}};
  const MapView v = MapView::Fit(pts, 1280, 720, 0.05, 10);
  for (size_t i = 0; i < 3; ++i) {
    const Pixel p = v.Project(pts[i]);
    EXPECT_GE(p.u, 0.05 * 1280 - 1);
    EXPECT_LE(p.u, 0.95 * 1280 + 1);
    EXPECT_GE(p.v, 0.05 * 720 - 1);
    EXPECT_LE(p.v, 0.95 * 720 + 1);
  }
  EXPECT_LT(v.Project({100, 0, 0}).v, v.Project({0, 0, 0}).v);  // north is up
  EXPECT_GT(v.Project({0, 100, 0}).u, v.Project({0, 0, 0}).u);  // east is right
  const MapView one = MapView::Fit({{3, 4, 0}}, 400, 400, 0.1, 10);  // one wearer: min extent
  EXPECT_NEAR(one.metres_per_pixel(), 10.0 / 320, 1e-12);
}

Avatar Standing(const std::string& name, Vec3 root, int color) {
  body::BodyModel m(body::BodyDimensions::FromHeight(1.75));
  body::SegmentArray q;
  q.fill(Quat{});
  const body::Joints j = m.Forward(q, root);
  Avatar a;
  a.name = name;
  a.color = WearerColor(color);
  for (int s = 0; s < kSegments; ++s) {
    a.inboard[s] = j.inboard[static_cast<size_t>(s)];
    a.outboard[s] = j.outboard[static_cast<size_t>(s)];
  }
  a.has_root = true;
  a.root = root;
  a.badge = "RTK  15/15";
  for (int k = 0; k < 20; ++k) a.trail.push_back({root.x - 0.2 * k, root.y + 0.1 * k, root.z});
  return a;
}

double Ground(const Avatar& a) { return std::max(a.outboard[11].z, a.outboard[14].z); }

TEST(Scene, DegenerateInputsNeverCrash) {
  const auto cam = PerspectiveCamera::LookAt({-6, -3, -2}, {0, 0, -0.9}, 320, 240, 50);
  cv::Mat img;
  EXPECT_EQ(DrawPerspective(&img, cam, {}, {}), 0);
  EXPECT_EQ(img.cols, 320);
  Avatar nan_all;
  for (int s = 0; s < kSegments; ++s) nan_all.inboard[s] = nan_all.outboard[s] = {kNaN, kNaN, kNaN};
  nan_all.root = {kNaN, kNaN, kNaN};
  nan_all.trail = {{kNaN, 0, 0}, {1, 1, 0}};
  Avatar missing = Standing("m", {0, 0, -0.95}, 1);
  for (int s = 3; s < kSegments; ++s) missing.look[s] = SegmentLook::kMissing;
  Avatar no_root = Standing("nr", {0, 2, -0.95}, 2);
  no_root.has_root = false;
  Avatar behind = Standing("behind", {-20, -10, -0.95}, 3);  // behind the camera
  Avatar huge = Standing("far", {1e7, 1e7, -0.95}, 4);
  Avatar straddling = Standing("straddle", {-6, -3, -0.95}, 5);  // the camera stands inside it
  const std::vector<Avatar> all = {nan_all, missing, no_root, behind, huge, straddling};
  SceneOptions o;
  o.ground_down = Ground(missing);
  const int visible = DrawPerspective(&img, cam, all, o);
  EXPECT_GE(visible, 2);
  EXPECT_LE(visible, 5);
  const MapView v = MapView::Fit({{0, 0, 0}, {kNaN, 1, 0}}, 320, 240, 0.1, 5);
  EXPECT_EQ(DrawMap(&img, v, all, o), 3);  // missing, behind, straddling: no root, NaN root and off-map skipped
}

TEST(Scene, NearerFigureIsDrawnOverTheFarther) {
  const auto cam = PerspectiveCamera::LookAt({-8, 0, -1}, {0, 0, -1}, 640, 480, 50);
  Avatar near = Standing("near", {-3, 0, -0.95}, 0), far = Standing("far", {3, 0, -0.95}, 1);
  near.badge.clear();
  far.badge.clear();
  near.name.clear();
  far.name.clear();
  SceneOptions o;
  o.ground_down = Ground(near);
  o.shadows = false;
  for (const auto& order : {std::vector<Avatar>{near, far}, std::vector<Avatar>{far, near}}) {
    cv::Mat img;
    DrawPerspective(&img, cam, order, o);
    const auto chest = cam.Project({-3, 0, -1.3});  // the near wearer's chest, in front of the far one's
    ASSERT_TRUE(chest);
    const cv::Vec3b px = img.at<cv::Vec3b>(static_cast<int>(chest->v), static_cast<int>(chest->u));
    const cv::Scalar want = WearerColor(0), other = WearerColor(1);
    const double d_want = std::abs(px[0] - want[0]) + std::abs(px[1] - want[1]) + std::abs(px[2] - want[2]);
    const double d_other = std::abs(px[0] - other[0]) + std::abs(px[1] - other[1]) + std::abs(px[2] - other[2]);
    EXPECT_LT(d_want, d_other);
  }
}

// A wide site: wearers kilometres apart become markers, and each gets a zoomed inset with its figure.
// Labels do not pile up: of two wearers whose labels would overlap only the nearer one's is drawn;
// apart, both are. Each badge has a colour no figure uses, so its pixels can be counted.
TEST(Scene, OverlappingLabelsKeepOnlyTheNearerOne) {
  const auto cam = PerspectiveCamera::LookAt({-8, 0, -1.5}, {0, 0, -1}, 640, 480, 50);
  auto badge_pixels = [](const cv::Mat& img, cv::Vec3b c) {
    int n = 0;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) n += img.at<cv::Vec3b>(y, x) == c;
    return n;
  };
  const cv::Vec3b red(0, 0, 255), blue(255, 0, 0);
  auto scene = [&](double far_y) {
    Avatar near = Standing("near", {-2, 0, -0.95}, 0), far = Standing("far", {2, far_y, -0.95}, 1);
    near.badge_color = cv::Scalar(0, 0, 255);
    far.badge_color = cv::Scalar(255, 0, 0);
    cv::Mat img;
    SceneOptions o;
    o.ground_down = Ground(near);
    DrawPerspective(&img, cam, {far, near}, o);  // the order given does not matter: nearest first
    return std::make_pair(badge_pixels(img, red), badge_pixels(img, blue));
  };
  const auto together = scene(0.1);
  EXPECT_GT(together.first, 100);
  EXPECT_EQ(together.second, 0);
  const auto apart = scene(4.0);
  EXPECT_GT(apart.first, 100);
  EXPECT_GT(apart.second, 100);
}

TEST(Scene, WideSiteMapHasMarkersAndZoomedInsets) {
  const std::vector<Avatar> w = {Standing("ann", {0, 0, -0.95}, 0), Standing("bob", {2500, 800, -0.95}, 1),
                                 Standing("cyd", {-900, 3100, -0.95}, 2)};
  std::vector<Vec3> roots;
  for (const auto& a : w) roots.push_back(a.root);
  const MapView v = MapView::Fit(roots, 1280, 720, 0.08, 10);
  ASSERT_GT(v.metres_per_pixel(), 1.0);  // figures would be far below a pixel
  cv::Mat img;
  SceneOptions o;
  o.title = "3 wearers";
  EXPECT_EQ(DrawMap(&img, v, w, o), 3);
  if (std::getenv("MOCAP_RENDER_TEST_OUT")) cv::imwrite(std::string(std::getenv("MOCAP_RENDER_TEST_OUT")) + "/wide_map.png", img);
  // Each inset (bottom row, right-aligned) holds many pixels of its wearer's colour.
  const int side = std::min(720 / 3, (1280 - 20) / 3 - 10);
  for (int i = 0; i < 3; ++i) {
    const cv::Rect box(1280 - 10 - (3 - i) * (side + 10), 720 - 50 - side, side, side);
    const cv::Mat in = img(box);
    const cv::Scalar c = WearerColor(i);
    long n = 0;
    for (int r = 4; r < in.rows - 4; ++r)
      for (int col = 4; col < in.cols - 4; ++col) {
        const cv::Vec3b p = in.at<cv::Vec3b>(r, col);
        n += std::abs(p[0] - c[0]) + std::abs(p[1] - c[1]) + std::abs(p[2] - c[2]) < 30;
      }
    EXPECT_GT(n, 300) << w[static_cast<size_t>(i)].name;
  }
}

// Golden image: two wearers, one with untracked legs and one stale, the full scene furniture.
cv::Mat GoldenScene() {
  Avatar a = Standing("ann", {0, 0, -0.95}, 0), b = Standing("bob", {1.5, 1.2, -0.95}, 1);
  for (int s = 9; s < kSegments; ++s) b.look[s] = SegmentLook::kUntracked;
  Avatar c = Standing("cyd", {-1.0, 2.0, -0.95}, 2);
  c.stale = true;
  const auto cam = PerspectiveCamera::LookAt({-6, -4, -2.5}, {0, 0.8, -0.9}, 640, 360, 50);
  SceneOptions o;
  o.ground_down = Ground(a);
  o.clock = "2026-12-13 12:00:00.0 UTC";
  o.title = "3 wearers";
  cv::Mat img;
  DrawPerspective(&img, cam, {a, b, c}, o);
  return img;
}

TEST(Scene, GoldenImage) {
  const cv::Mat img = GoldenScene();
  const std::string golden = std::string(MOCAP_TEST_DATA_DIR) + "/render/golden_scene.png";
  if (std::getenv("MOCAP_WRITE_GOLDEN")) cv::imwrite(golden, img);
  const cv::Mat want = cv::imread(golden, cv::IMREAD_COLOR);
  ASSERT_FALSE(want.empty()) << golden;
  ASSERT_EQ(want.size(), img.size());
  cv::Mat diff;
  cv::absdiff(img, want, diff);
  long ok = 0;
  for (int r = 0; r < diff.rows; ++r)
    for (int c = 0; c < diff.cols; ++c) {
      const cv::Vec3b d = diff.at<cv::Vec3b>(r, c);
      ok += d[0] <= 40 && d[1] <= 40 && d[2] <= 40;
    }
  const double conform = static_cast<double>(ok) / static_cast<double>(diff.total());
  if (conform < 0.995) cv::imwrite("golden_scene_actual.png", img);
  EXPECT_GE(conform, 0.995) << "actual image saved as golden_scene_actual.png in the test's directory";
}

}  // namespace
}  // namespace mocap::render
