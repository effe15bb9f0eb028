// mocap-bench-render: frames per second compositing N wearers at 1280x720 on one core (Google
// Benchmark; items_per_second = frames per second). Wearers stand in the reference pose spread over
// a 20 m square (perspective, the fixed camera framing them all) or a 2 km site (map view).
// --png-dir DIR: also writes the measured frames (perspective_N.png, map_N.png) to look at.
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstring>
#include <random>
#include <string>

#include "gbench_main.h"
#include "mocap/body/body_model.h"
#include "mocap/render/camera.h"
#include "mocap/render/scene.h"

using namespace mocap;

namespace {

std::vector<render::Avatar> Wearers(int n, double spread) {
  body::BodyModel m(body::BodyDimensions::FromHeight(1.75));
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-spread / 2, spread / 2), h(-M_PI, M_PI);
  std::vector<render::Avatar> out;
  for (int i = 0; i < n; ++i) {
    body::SegmentArray q;
    q.fill(FromAxisAngle({0, 0, 1}, h(rng)));
    const Vec3 root{u(rng), u(rng), -0.95};
    const body::Joints j = m.Forward(q, root);
    render::Avatar a;
    a.name = "w" + std::to_string(i);
    a.color = render::WearerColor(i);
    for (int s = 0; s < render::kSegments; ++s) {
      a.inboard[s] = j.inboard[static_cast<size_t>(s)];
      a.outboard[s] = j.outboard[static_cast<size_t>(s)];
    }
    a.has_root = true;
    a.root = root;
    a.badge = "RTK  15/15";
    for (int k = 0; k < 150; ++k) a.trail.push_back({root.x - 0.05 * k, root.y, root.z});
    out.push_back(a);
  }
  return out;
}

std::string g_png_dir;

void Save(const char* view, benchmark::State& st, const cv::Mat& img) {
  if (!g_png_dir.empty()) cv::imwrite(g_png_dir + "/" + view + "_" + std::to_string(st.range(0)) + ".png", img);
}

void Perspective(benchmark::State& st) {
  cv::setNumThreads(1);
  const auto w = Wearers(static_cast<int>(st.range(0)), 20);
  const auto cam = render::PerspectiveCamera::LookAt({-22, -15, -9}, {0, 0, -0.9}, 1280, 720, 50);
  render::SceneOptions o;
  o.ground_down = 0;
  o.grid_extent = 30;
  o.clock = "2026-12-13 12:00:00.0 UTC";
  cv::Mat img;
  for (auto _ : st) {
    render::DrawPerspective(&img, cam, w, o);
    benchmark::DoNotOptimize(img.data);
  }
  st.SetItemsProcessed(st.iterations());
  Save("perspective", st, img);
}

void Map(benchmark::State& st) {
  cv::setNumThreads(1);
  const auto w = Wearers(static_cast<int>(st.range(0)), 2000);
  std::vector<Vec3> roots;
  for (const auto& a : w) roots.push_back(a.root);
  const render::MapView v = render::MapView::Fit(roots, 1280, 720, 0.05, 10);
  render::SceneOptions o;
  cv::Mat img;
  for (auto _ : st) {
    render::DrawMap(&img, v, w, o);
    benchmark::DoNotOptimize(img.data);
  }
  st.SetItemsProcessed(st.iterations());
  Save("map", st, img);
}

}  // namespace

BENCHMARK(Perspective)->Arg(1)->Arg(10)->Arg(100)->Unit(benchmark::kMillisecond);
BENCHMARK(Map)->Arg(1)->Arg(10)->Arg(100)->Unit(benchmark::kMillisecond);
int main(int argc, char** argv) {
  return mocap::bench::GoogleBenchmarkMain(
      argc, argv, "mocap-bench-render", "The cost of drawing a frame of 1, 10 and 100 wearers (Google Benchmark).",
      [](mocap::FlagParser& flags) { flags.AddString("png-dir", 0, &g_png_dir, "DIR", "also write each scene drawn as a PNG"); });
}
