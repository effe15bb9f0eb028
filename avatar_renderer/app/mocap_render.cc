// mocap-render: composites the positioned avatars of every wearer, from a recorded LCM log (-i, as
// fast as it can, with a progress bar) or live (-l), into PNG snapshots and/or an MP4 at 25 fps.
// Thin shell: the drawing is mocap::render (camera.h, scene.h).
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#ifdef MOCAP_HAVE_HIGHGUI
#include <opencv2/highgui.hpp>
#endif

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "mocap/common/lcm_decode.h"
#include "mocap/link/auth.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/clock_offset.h"
#include "mocap/common/flags.h"
#include "mocap/common/limits.h"
#include "mocap/io/progress.h"
#include "mocap/io/line_reader.h"
#include "mocap/io/clock.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/udpm_receiver.h"
#include "mocap/render/camera.h"
#include "mocap/render/scene.h"
#include "mocap/root_fix_t.hpp"
#include "mocap/sensor_health_t.hpp"

using namespace mocap;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

const char* FixName(int8_t t) {
  switch (t) {
    case root_fix_t::FIX_2D: return "2D";
    case root_fix_t::FIX_3D: return "GPS";
    case root_fix_t::FIX_DGPS: return "DGPS";
    case root_fix_t::FIX_RTK_FLOAT: return "RTK float";
    case root_fix_t::FIX_RTK_FIXED: return "RTK";
    case root_fix_t::FIX_UWB: return "UWB";
    case root_fix_t::FIX_ESTIMATED: return "DR";
    case root_fix_t::FIX_SIMULATED: return "SIM";
    default: return "no fix";
  }
}

struct WearerState {
  body_posture_t posture{};
  bool have_posture = false;
  int8_t fix_type = -1;
  int64_t fix_utime = 0;
  std::deque<Vec3> trail;
  int64_t last_trail_utime = 0;
  std::map<std::string, std::pair<int8_t, int64_t>> sensor_state;  // segment -> (STATE_*, receive time)
  int index = 0;
  // Receive clock - this wearer's postures' clock: each body computer keeps its own time, so each
  // wearer's staleness is judged on its own clock.
  ClockOffset clock;
};

class Renderer {
 public:
  struct Options {
    std::string view = "perspective", follow, prefix;
    int width = 1280, height = 720;
    double trail_s = 30, stale_s = 1.0;
  };
  explicit Renderer(Options o) : o_(std::move(o)) {}
  /// --key: draw only what carries the site key's valid MAC (a field site's base group can be
  /// reached by anyone on the radio network; see link/README.md).
  std::unique_ptr<link::Verifier> verifier;
  long auth_refused = 0;

  // Every coordinate finite-or-NaN (NaN: untracked / no root) and on the site (mocap::limits):
  // a posture 1e17 m away is damaged, and drawing it would make every view degenerate.
  static bool Plausible(const body_posture_t& p) {
    auto ok = [](double v) { return std::isnan(v) || std::fabs(v) <= limits::kMaxLocalCoordinateM; };
    for (int k = 0; k < 3; ++k)
      if (!ok(p.p_w_root[k])) return false;
    for (int s = 0; s < render::kSegments; ++s)
      for (int k = 0; k < 3; ++k)
        if (!ok(p.p_w_inboard[s][k]) || !ok(p.p_w_outboard[s][k])) return false;
    return true;
  }

  long bad_messages = 0, wearers_refused = 0;

  void OnEvent(const std::string& channel, const void* data, int len, int64_t utime) {
    const std::string pre = o_.prefix + "MOCAP/";
    if (channel.compare(0, pre.size(), pre) != 0) return;
    const std::string rest = channel.substr(pre.size());
    const size_t slash = rest.find('/');
    if (slash == std::string::npos) return;
    const std::string wearer = rest.substr(0, slash), kind = rest.substr(slash + 1);
    if (!channels::IsValidWearerName(wearer)) {
      ++bad_messages;
      return;
    }
    const bool health = kind.size() > 7 && kind.compare(kind.size() - 7, 7, "/HEALTH") == 0;
    if (verifier && (kind == "POSTURE" || kind == "FIX" || health)) {  // what it draws
      size_t n = 0;
      if (len < 0 || verifier->Verify(channel, static_cast<const uint8_t*>(data), static_cast<size_t>(len), &n) != link::Verdict::kValid) {
        ++auth_refused;
        return;
      }
      len = static_cast<int>(n);
    }
    if (kind == "POSTURE") {
      body_posture_t p{};
      // A posture must name its channel's wearer.
      if (!DecodeLcm(&p, data, len) || p.wearer != wearer || !Plausible(p)) {
        ++bad_messages;
        return;
      }
      WearerState* wp = Get(wearer);
      if (!wp) return;
      WearerState& w = *wp;
      w.posture = p;
      w.have_posture = true;
      if (p.utime > 0) {
        clock_.Update(utime, p.utime);
        w.clock.Update(utime, p.utime);
      }
      const Vec3 r{p.p_w_root[0], p.p_w_root[1], p.p_w_root[2]};
      if (std::isfinite(r.x) && p.utime - w.last_trail_utime > 200000) {
        w.trail.push_back(r);
        w.last_trail_utime = p.utime;
        while (w.trail.size() > static_cast<size_t>(o_.trail_s * 5)) w.trail.pop_front();
      }
    } else if (kind.size() > 7 && kind.compare(kind.size() - 7, 7, "/HEALTH") == 0) {  // <segment>/HEALTH
      sensor_health_t h{};
      const std::string segment = kind.substr(0, kind.size() - 7);
      if (!DecodeLcm(&h, data, len) || h.wearer != wearer || !SegmentFromName(segment)) {
        ++bad_messages;
        return;
      }
      if (WearerState* w = Get(wearer)) w->sensor_state[segment] = {h.state, utime};
    } else if (kind == "FIX") {
      root_fix_t f{};
      if (!DecodeLcm(&f, data, len) || f.wearer != wearer) {
        ++bad_messages;
        return;
      }
      WearerState* w = Get(wearer);
      if (!w) return;
      w->fix_type = f.fix_type;
      w->fix_utime = utime;
    }
  }

  cv::Mat Draw(int64_t now_utime) {
    std::vector<render::Avatar> avatars;
    std::vector<Vec3> roots;
    const render::Avatar* followed = nullptr;
    for (auto& [name, w] : wearers_) {
      if (!w.have_posture) continue;
      render::Avatar a;
      a.name = name;
      a.color = render::WearerColor(w.index);
      const body_posture_t& p = w.posture;
      a.stale = now_utime - w.clock.offset() - p.utime > static_cast<int64_t>(o_.stale_s * 1e6);
      int tracked = 0;
      for (int s = 0; s < render::kSegments; ++s) {
        a.inboard[s] = {p.p_w_inboard[s][0], p.p_w_inboard[s][1], p.p_w_inboard[s][2]};
        a.outboard[s] = {p.p_w_outboard[s][0], p.p_w_outboard[s][1], p.p_w_outboard[s][2]};
        switch (p.segment_state[s]) {
          case body_posture_t::SEGMENT_TRACKED: a.look[s] = render::SegmentLook::kTracked; ++tracked; break;
          case body_posture_t::SEGMENT_STALE: a.look[s] = render::SegmentLook::kStale; break;
          default: a.look[s] = render::SegmentLook::kUntracked; break;
        }
      }
      a.has_root = std::isfinite(p.p_w_root[0]) && std::isfinite(p.p_w_root[1]);
      a.root = a.has_root ? Vec3{p.p_w_root[0], p.p_w_root[1], p.p_w_root[2]} : Vec3{};
      if (!a.has_root && std::isfinite(a.inboard[0].x) && std::isfinite(a.inboard[0].y)) {
        a.root = a.inboard[0];  // no position source: the body where fusion placed it (ROOT_NONE)
        a.has_root = true;
      }
      const bool fix_fresh = w.fix_type >= 0 && now_utime - w.fix_utime < 3000000;
      // Sensors whose health (within 3 s) is not OK: degraded, no data or reopening.
      int unhealthy = 0;
      for (const auto& [seg, st] : w.sensor_state)
        unhealthy += now_utime - st.second < 3000000 && st.first != sensor_health_t::STATE_OK;
      char badge[64];
      if (unhealthy > 0)
        std::snprintf(badge, sizeof badge, "%s  %d/15  %d sensor%s!", fix_fresh ? FixName(w.fix_type) : "no fix", tracked,
                      unhealthy, unhealthy == 1 ? "" : "s");
      else
        std::snprintf(badge, sizeof badge, "%s  %d/15", fix_fresh ? FixName(w.fix_type) : "no fix", tracked);
      a.badge = badge;
      a.badge_color = !fix_fresh || w.fix_type == 0 || unhealthy > 0 ? cv::Scalar(40, 40, 200)
                      : p.root_state == body_posture_t::ROOT_FIX ? cv::Scalar(60, 150, 60) : cv::Scalar(0, 140, 230);
      a.trail.assign(w.trail.begin(), w.trail.end());
      if (a.has_root) roots.push_back(a.root);
      avatars.push_back(a);
    }
    for (const auto& a : avatars)
      if (a.name == o_.follow) followed = &a;
    if (!followed && !avatars.empty()) followed = &avatars.front();
    render::SceneOptions so;
    char clock[64];
    const int64_t shown = now_utime - clock_.offset();  // the samples' time
    const time_t t = static_cast<time_t>(shown / 1000000);
    tm g{};
    gmtime_r(&t, &g);
    std::snprintf(clock, sizeof clock, "%04d-%02d-%02d %02d:%02d:%02d.%01d UTC", g.tm_year + 1900, g.tm_mon + 1, g.tm_mday,
                  g.tm_hour, g.tm_min, g.tm_sec, static_cast<int>(shown / 100000 % 10));
    so.clock = clock;
    char title[64];
    std::snprintf(title, sizeof title, "%zu wearer%s", avatars.size(), avatars.size() == 1 ? "" : "s");
    so.title = title;
    cv::Mat img;
    if (o_.view == "map") {
      std::vector<Vec3> pts = roots;  // fit the wearers and their trails
      for (const auto& a : avatars) pts.insert(pts.end(), a.trail.begin(), a.trail.end());
      render::MapView v = render::MapView::Fit(pts, o_.width, o_.height, 0.08, 6);
      if (1.8 / v.metres_per_pixel() < 25) {  // markers with zoomed insets along the bottom: fit above them
        const int top = o_.height * 62 / 100;
        const render::MapView f = render::MapView::Fit(pts, o_.width, top, 0.08, 6);
        v = render::MapView(f.centre_n() - (o_.height / 2.0 - top / 2.0) * f.metres_per_pixel(), f.centre_e(),
                            f.metres_per_pixel(), o_.width, o_.height);
      }
      render::DrawMap(&img, v, avatars, so);
      return img;
    }
    // Ground: the lowest foot among the wearers (else 0).
    double ground = -1e300;
    for (const auto& a : avatars)
      for (int s : {11, 14})
        if (std::isfinite(a.outboard[s].z)) ground = std::max(ground, a.outboard[s].z);
    so.ground_down = ground > -1e299 ? ground : 0;
    Vec3 target{0, 0, so.ground_down - 0.9};
    if (o_.view == "follow" && followed) {
      target = {followed->root.x, followed->root.y, so.ground_down - 0.9};
      if (!have_fixed_) fixed_target_ = target;
    } else {
      if (!have_fixed_) {  // the fixed camera: framed on the first frame's wearers, then kept
        Vec3 c;
        for (const Vec3& r : roots) c += r;
        if (!roots.empty()) c = c * (1.0 / static_cast<double>(roots.size()));
        fixed_target_ = {c.x, c.y, so.ground_down - 0.9};
        double spread = 0;
        for (const Vec3& r : roots) spread = std::max(spread, std::hypot(r.x - c.x, r.y - c.y));
        fixed_distance_ = std::max(6.0, 2.2 * spread + 4);
        have_fixed_ = true;
      }
      target = fixed_target_;
    }
    const double d = o_.view == "follow" ? 6.0 : fixed_distance_;
    Vec3 eye{target.x - 0.8 * d, target.y - 0.55 * d, target.z - 0.35 * d};
    if (o_.view == "follow" && followed) {
      // Behind the wearer, over the right shoulder: the heading of its walk over the trail (when it
      // moved), else where its feet point; smoothed so that the camera does not shake.
      double h = follow_heading_;
      const auto& tr = followed->trail;
      if (tr.size() >= 10 && std::hypot(tr.back().x - tr[tr.size() - 10].x, tr.back().y - tr[tr.size() - 10].y) > 0.5) {
        h = std::atan2(tr.back().y - tr[tr.size() - 10].y, tr.back().x - tr[tr.size() - 10].x);
      } else {
        const Vec3 f = followed->outboard[11] - followed->inboard[11];
        if (std::isfinite(f.x) && std::isfinite(f.y) && std::hypot(f.x, f.y) > 0.05) h = std::atan2(f.y, f.x);
      }
      if (!have_heading_) follow_heading_ = h, have_heading_ = true;
      follow_heading_ += 0.1 * std::remainder(h - follow_heading_, 2 * M_PI);
      const double back = follow_heading_ + M_PI - 0.5;  // behind, 30 deg to the right
      eye = {target.x + 0.92 * d * std::cos(back), target.y + 0.92 * d * std::sin(back), target.z - 0.38 * d};
    }
    so.grid_centre = target;
    so.grid_extent = std::max(15.0, 2 * d);
    try {
      const auto cam = render::PerspectiveCamera::LookAt(eye, target, o_.width, o_.height, 50);
      render::DrawPerspective(&img, cam, avatars, so);
    } catch (const std::invalid_argument&) {
      // No perspective of this frame (wearers so far apart that the camera degenerates): the map.
      ++camera_fallbacks;
      const std::string v = o_.view;
      o_.view = "map";
      img = Draw(now_utime);
      o_.view = v;
    }
    return img;
  }

  long camera_fallbacks = 0;

 private:
  // At most kMaxWearers are drawn (a flood of names cannot grow the process without bound);
  // beyond, new names are counted in wearers_refused.
  static constexpr size_t kMaxWearers = 1000;
  WearerState* Get(const std::string& name) {
    auto it = wearers_.find(name);
    if (it != wearers_.end()) return &it->second;
    if (wearers_.size() >= kMaxWearers) {
      ++wearers_refused;
      return nullptr;
    }
    it = wearers_.try_emplace(name).first;
    it->second.index = static_cast<int>(wearers_.size()) - 1;
    return &it->second;
  }
  Options o_;
  std::map<std::string, WearerState> wearers_;
  // Receive clock - the postures' clock, us: 0 unless they are > 2 s apart (a log played live by
  // lcm-logplayer), so that such postures are not all drawn stale.
  ClockOffset clock_;
  bool have_fixed_ = false;
  Vec3 fixed_target_;
  double fixed_distance_ = 8;
  double follow_heading_ = 0;
  bool have_heading_ = false;
};

struct LiveHandler {
  Renderer* r;
  int64_t last_utime = 0;
  void Handle(const lcm::ReceiveBuffer* rb, const std::string& channel) {
    r->OnEvent(channel, rb->data, static_cast<int>(rb->data_size), rb->recv_utime);
    last_utime = rb->recv_utime;
  }
};

#ifdef MOCAP_HAVE_HIGHGUI
// Whether a window can be opened: tried in a child process, because a GUI toolkit that cannot
// reach the display may abort the process (Qt does) instead of reporting an error.
bool WindowWorks() {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    cv::namedWindow("mocap-render", cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
    cv::destroyAllWindows();
    _exit(0);
  }
  int st = 0;
  return pid > 0 && waitpid(pid, &st, 0) == pid && WIFEXITED(st) && WEXITSTATUS(st) == 0;
}
#endif


}  // namespace

int main(int argc, char** argv) {
  FlagParser flags("mocap-render",
                   "Composites every wearer's avatar (postures, root positions, fix status) from an LCM log or live\n"
                   "into PNG snapshots, an MP4 at 25 fps and/or a live window (--window: where a display exists and\n"
                   "OpenCV highgui was found at build time; q or Esc closes it). A damaged log is rendered up to\n"
                   "the damage; an event more than 60 s after the one before (a corrupt time) is drawn without\n"
                   "the frames of the jump.");
  flags.AddExit(exit_code::kOk, "done");
  flags.AddExit(exit_code::kFailure, "an I/O error, no display, or nothing to draw");
  flags.AddExit(exit_code::kUsage, "bad flags");
  flags.AddExit(exit_code::kDamagedInput, "a damaged log (rendered up to the damage, named on stderr with its byte offset)");
  std::string input, url, png, png_dir, mp4, view = "perspective", follow, prefix, size = "1280x720", codec = "h264";
  double duration = 10, png_at = -1, fps = 25, speed = 1;
  bool window = false;
  flags.AddString("input-file", 'i', &input, "LOG", "LCM log to render (as fast as possible); default: live");
  flags.AddString("lcm-url", 'l', &url, "URL", "live: LCM URL (default $LCM_DEFAULT_URL)");
  flags.AddDouble("duration", 0, &duration, "live: seconds to render (default 10)");
  flags.AddString("png", 0, &png, "FILE", "write one snapshot: the last frame, or the frame at --png-at");
  flags.AddDouble("png-at", 0, &png_at, "seconds after the first posture for --png (default: the last frame)");
  flags.AddString("png-dir", 0, &png_dir, "DIR", "write every frame as DIR/frame_NNNNNN.png");
  flags.AddString("mp4", 0, &mp4, "FILE", "write an MP4 video (H.264, which browsers play; see --codec)");
  flags.AddString("codec", 0, &codec, "h264|mpeg4",
                  "--mp4's codec: h264 (avc1; falls back to mpeg4 with a message where OpenCV's FFmpeg has no H.264 "
                  "encoder) or mpeg4 (MPEG-4 Part 2, mp4v: older players; browsers do not play it) (default h264)");
  flags.AddDouble("fps", 0, &fps, "frame rate (default 25)");
  flags.AddString("view", 0, &view, "perspective|follow|map", "camera (default perspective: fixed, framed on the first frame)");
  flags.AddString("follow", 0, &follow, "WEARER", "the wearer the follow view tracks (default the first)");
  flags.AddString("size", 0, &size, "WxH", "image size (default 1280x720)");
  flags.AddString("prefix", 0, &prefix, "TEXT", "channel prefix before MOCAP/");
  flags.AddBool("window", 0, &window, "show the frames in a window (q or Esc closes it)");
  std::string key_file;
  flags.AddString("key", 'k', &key_file, "FILE",
                  "the site key ([siphash|blake2b] 64 hex digits, a file of mode 0600): draw only postures, fixes and health with its valid\n"
                  "MAC (the rest counted); for a field site's base, where the radio network can reach the group");
  flags.AddDouble("speed", 0, &speed, "with --window, from a log: playback speed, x real time (0 = as fast as possible)");
  Renderer::Options ro;
  try {
    flags.ParseOrExit(argc, argv);
    if (std::sscanf(size.c_str(), "%dx%d", &ro.width, &ro.height) != 2 || ro.width < 64 || ro.height < 64 || ro.width > 7680 || ro.height > 4320)
      throw FlagError("--size: want WxH between 64x64 and 7680x4320, got '" + size + "'");
    if (codec != "h264" && codec != "mpeg4") throw FlagError("--codec: h264 or mpeg4, got '" + codec + "'");
    if (view != "perspective" && view != "follow" && view != "map") throw FlagError("--view: '" + view + "' is not perspective, follow or map");
    if (!(fps >= 1 && fps <= 120)) throw FlagError("--fps: must be in 1..120");
    if (png.empty() && png_dir.empty() && mp4.empty() && !window)
      throw FlagError("nothing to write: give --png, --png-dir, --mp4 or --window");
    if (!(speed >= 0 && speed <= 1000)) throw FlagError("--speed: must be in 0..1000");
#ifndef MOCAP_HAVE_HIGHGUI
    if (window)
      throw FlagError("--window: this mocap-render was built without OpenCV highgui (install libopencv-highgui-dev, rebuild)");
#endif
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mocap-render: %s\n", e.what());
    return 2;
  }
  if (window) {
    const char* d = std::getenv("DISPLAY");
    const char* wl = std::getenv("WAYLAND_DISPLAY");
    if ((!d || !*d) && (!wl || !*wl)) {
      std::fprintf(stderr, "mocap-render: --window: no display (DISPLAY is not set); write --png or --mp4 instead\n");
      return 1;
    }
#ifdef MOCAP_HAVE_HIGHGUI
    if (!WindowWorks()) {
      std::fprintf(stderr, "mocap-render: --window: cannot open a window on display '%s'; write --png or --mp4 instead\n",
                   d ? d : wl);
      return 1;
    }
#endif
  }
  ro.view = view;
  ro.follow = follow;
  ro.prefix = prefix;
  Renderer r(ro);
  if (!key_file.empty()) {
    try {
      r.verifier = std::make_unique<link::Verifier>(link::ParseSiteKey(io::ReadSecretFile(key_file)));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mocap-render: --key: %s\n", e.what());
      return 2;
    }
  }
  cv::VideoWriter video;
  if (!mp4.empty()) {
    const cv::Size size(ro.width, ro.height);
    bool open = codec == "h264" && video.open(mp4, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps, size);
    if (codec == "h264" && !open)
      std::fprintf(stderr,
                   "mocap-render: %s: no H.264 encoder (OpenCV's FFmpeg has none for avc1 here, or the size %dx%d is odd): "
                   "writing MPEG-4 Part 2 (mp4v), which browsers do not play; install an FFmpeg with libx264\n",
                   mp4.c_str(), ro.width, ro.height);
    if (!open) open = video.open(mp4, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, size);
    if (!open) {
      std::fprintf(stderr, "mocap-render: %s\n",
                   io::CannotWrite(mp4, "OpenCV's video writer refused it (the extension must be .mp4 or .avi)").c_str());
      return 1;
    }
  }
  if (!png_dir.empty()) mkdir(png_dir.c_str(), 0755);
  const int64_t frame_us = static_cast<int64_t>(1e6 / fps);
  long frames = 0;
  int64_t first = 0, next_frame = 0;
  cv::Mat last, at_frame;
  const auto wall0 = std::chrono::steady_clock::now();
  auto emit = [&](int64_t t) {
    last = r.Draw(t);
    if (video.isOpened()) video.write(last);
#ifdef MOCAP_HAVE_HIGHGUI
    if (window) {
      if (!input.empty() && speed > 0) {  // a log in the window: at its own pace (x speed)
        const auto due = wall0 + std::chrono::microseconds(static_cast<int64_t>((t - first) / speed));
        std::this_thread::sleep_until(due);
      }
      if (frames == 0) cv::namedWindow("mocap-render", cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
      cv::imshow("mocap-render", last);
      const int key = cv::waitKey(1);
      if (key == 'q' || key == 'Q' || key == 27) g_stop = true;
      if (frames > 2 && cv::getWindowProperty("mocap-render", cv::WND_PROP_VISIBLE) < 1) g_stop = true;  // closed
    }
#endif
    if (!png_dir.empty()) {
      char name[64];
      std::snprintf(name, sizeof name, "/frame_%06ld.png", frames);
      cv::imwrite(png_dir + name, last);
    }
    if (png_at >= 0 && at_frame.empty() && t - first >= static_cast<int64_t>(png_at * 1e6)) at_frame = last.clone();
    ++frames;
  };
  signal(SIGINT, OnSignal);
  signal(SIGTERM, OnSignal);
  bool damaged = false;
  if (!input.empty()) {
    std::unique_ptr<io::LcmLogReader> log;
    try {
      log = std::make_unique<io::LcmLogReader>(input);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mocap-render: %s\n", e.what());
      return 1;
    }
    const double total = log->size() > 0 ? static_cast<double>(log->size()) : 1;
    io::Progress bar("mocap-render");
    io::LogEvent ev;
    long time_jumps = 0;
    while (!g_stop && log->Next(&ev)) {
      if (ev.channel.find("/POSTURE") != std::string::npos && first == 0) {
        first = ev.timestamp;
        next_frame = first;
      }
      // A time far ahead (or behind) of the frames is a discontinuity, not hours of frames to draw.
      if (first != 0 && (ev.timestamp - next_frame > 60000000 || ev.timestamp < next_frame - 60000000)) {
        if (++time_jumps <= 3)
          bar.Message("mocap-render: event at byte " + std::to_string(ev.offset) + " jumps " +
                      std::to_string(1e-6 * static_cast<double>(ev.timestamp - next_frame)) + " s in time: not drawn as frames");
        continue;
      }
      while (first != 0 && ev.timestamp >= next_frame + frame_us) {
        next_frame += frame_us;
        emit(next_frame);
      }
      r.OnEvent(ev.channel, ev.data.data(), static_cast<int>(ev.data.size()), ev.timestamp);
      bar.Update(static_cast<double>(log->offset()) / total, std::to_string(frames) + " frames");
    }
    if (log->damaged()) {
      bar.Message("mocap-render: " + log->damage() + "; rendered up to it");
      damaged = true;
    }
    if (first != 0) emit(next_frame + frame_us);
    bar.Update(static_cast<double>(log->offset()) / total, std::to_string(frames) + " frames");
    bar.Finish(std::to_string(frames) + " frames");
  } else {
    // udpm://: read the group with recvmmsg (at 100 wearers LCM's receive path would fill a core
    // with samples this process does not draw); other providers through LCM.
    if (url.empty()) {
      const char* env = std::getenv("LCM_DEFAULT_URL");
      url = env ? env : "udpm://239.255.76.67:7667?ttl=0";
    }
    LiveHandler h{&r};
    std::unique_ptr<lcm::LCM> lcm;
    std::unique_ptr<io::UdpmReceiver> rx;
    io::UdpmAddress ua;
    try {
      if (io::ParseUdpmUrl(url, &ua)) rx = std::make_unique<io::UdpmReceiver>(ua);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mocap-render: %s\n", e.what());
      return 1;
    }
    if (!rx) {
      lcm = std::make_unique<lcm::LCM>(url);
      if (!lcm->good()) {
        std::fprintf(stderr, "mocap-render: cannot create LCM (lcm_url '%s')\n", url.c_str());
        return 1;
      }
      lcm->subscribe(".*", &LiveHandler::Handle, &h);
    }
    const io::UdpmReceiver::Handler on_datagram = [&](const std::string& ch, const uint8_t* data, int size) {
      const int64_t now = io::NowUtime();
      r.OnEvent(ch, data, size, now);
      h.last_utime = now;
    };
    const auto t0 = std::chrono::steady_clock::now();
    const auto end = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(duration));
    auto next = t0;
    std::fprintf(stderr, "mocap-render: listening on %s for %g s\n", url.c_str(), duration);
    io::Progress bar("mocap-render live");
    while (!g_stop && std::chrono::steady_clock::now() < end) {
      if (rx) {
        pollfd p{rx->fd(), POLLIN, 0};
        if (poll(&p, 1, 5) > 0) rx->Drain(on_datagram);
      } else {
        lcm->handleTimeout(5);
      }
      if (std::chrono::steady_clock::now() >= next && h.last_utime != 0) {
        if (first == 0) first = h.last_utime;
        emit(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
        next += std::chrono::microseconds(frame_us);
        bar.Update(std::min(1.0, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / duration),
                   std::to_string(frames) + " frames");
      }
    }
    bar.Finish();
  }
  if (frames == 0) {
    std::fprintf(stderr, "mocap-render: no postures to draw\n");
    return 1;
  }
  if (!png.empty() && !cv::imwrite(png, at_frame.empty() ? last : at_frame)) {
    std::fprintf(stderr, "mocap-render: %s\n", io::CannotWrite(png, "OpenCV cannot encode it (the extension must be .png or .jpg)").c_str());
    return 1;
  }
  std::fprintf(stderr, "mocap-render: %ld frames%s%s%s%s, %ld malformed messages skipped%s%s\n", frames,
               png.empty() ? "" : ", ", png.c_str(), mp4.empty() ? "" : ", ", mp4.c_str(), r.bad_messages,
               r.verifier ? (", " + std::to_string(r.auth_refused) + " without a valid MAC refused").c_str() : "",
               r.wearers_refused ? (", " + std::to_string(r.wearers_refused) + " messages of wearers beyond 1000 ignored").c_str()
                                 : "");
  return damaged ? 3 : 0;
}
