// The real x-IMU3 recording played as a live site (ops/examples/xio_walk.conf): one mocap-sensord
// per device over real multicast, started in step by mocap-launch (replay.start = site), a live
// mocap-fusiond and the recorder. Its walk must be the one the offline path (mocap-import +
// replay) computes from the same files: the devices played out of step would bend the joints.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>

#include "mocap/common/lcm_decode.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/line_reader.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/io/netns.h"
#include "mocap/ops/gait_eval.h"
#include "mocap/ops/recording_import.h"
#include "mocap/ops/replay.h"
#include "support/process.h"

using namespace mocap;

TEST(LiveRecording, SevenXimu3DaemonsInStepGiveTheOfflineWalk) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "needs the private network namespace (ctest runs it in one)";
  char tmpl[] = "/tmp/mocap_live_recording_test_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  // The example site with the data folder's absolute path, the first ~9 s of the recording (the
  // daemons' duration counts from their start, 2 s before the site's).
  std::string site = io::ReadFile(std::string(MOCAP_SOURCE_DIR) + "/ops/examples/xio_walk.conf");
  for (size_t at; (at = site.find("= tests/data/")) != std::string::npos;)
    site.replace(at, 13, std::string("= ") + MOCAP_TEST_DATA_DIR + "/");
  site.replace(site.find("sensor_defaults.duration = 20"), 29, "sensor_defaults.duration = 11");
  io::WriteFile(dir + "/site.conf", site);
  const test::Proc p = test::Spawn(std::string(MOCAP_BIN_DIR) + "/mocap-launch",
                                   {"-c", dir + "/site.conf", "--record", "--duration", "14", "-q", "--out-dir", dir,
                                    "--status-period", "0"},
                                   dir + "/launch.txt");
  ASSERT_EQ(test::Wait(p, 60), 0) << test::Slurp(dir + "/launch.txt");
  const ops::FusedRecording live = ops::LoadFusedRecording(dir + "/xio_walk.lcmlog", "walker");
  ASSERT_GT(live.frames.size(), 600u) << test::Slurp(dir + "/launch.txt");

  // Offline: the same files through mocap-import's library and the replay.
  const ops::Trial t = ops::FindXioTrial(std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body");
  ops::ImportOptions io_opt;
  io_opt.wearer = "walker";
  ops::ImportTrial(t, ops::AssignSegments(t, {}, nullptr, nullptr), io_opt, dir + "/import.lcmlog");
  ops::ReplayOptions ro;
  ro.fusion.Set("capture_after", "1", "test");
  ro.fusion.Set("publish_orientations", "true", "test");
  ro.posture_log = dir + "/offline.lcmlog";
  ops::Replay(dir + "/import.lcmlog", ro);
  const ops::FusedRecording off = ops::LoadFusedRecording(dir + "/offline.lcmlog", "walker");

  // Both from their first posture, over the first 7 s (no swing at either end).
  const ops::GaitReport a = ops::EvaluateGait(live.frames, 0, 7.0), b = ops::EvaluateGait(off.frames, 0, 7.0);
  ASSERT_GT(a.frames, 500);  // ~100 postures per s after the capture at 1 s
  ASSERT_GT(b.frames, 500);
  std::printf("live / offline: swings %d+%d / %d+%d, knee peak max %.1f, %.1f / %.1f, %.1f deg, hip range %.1f, %.1f / "
              "%.1f, %.1f deg, knee rotation RMS %.2f, %.2f / %.2f, %.2f deg\n",
              a.left.swings, a.right.swings, b.left.swings, b.right.swings, a.left.knee_peak_max, a.right.knee_peak_max,
              b.left.knee_peak_max, b.right.knee_peak_max, a.left.hip_range_median, a.right.hip_range_median,
              b.left.hip_range_median, b.right.hip_range_median, a.hinge.left_rotation_rms, a.hinge.right_rotation_rms,
              b.hinge.left_rotation_rms, b.hinge.right_rotation_rms);
  // Frame by frame on the recording's time line (both start at its first sample): the knees.
  double sum = 0;
  int n = 0;
  size_t j = 0;
  for (size_t i = 0; i < a.t.size(); ++i) {
    while (j + 1 < b.t.size() && std::fabs(b.t[j + 1] - a.t[i]) <= std::fabs(b.t[j] - a.t[i])) ++j;
    if (std::fabs(b.t[j] - a.t[i]) > 0.006) continue;
    for (body::Joint k : {body::Joint::kLeftKnee, body::Joint::kRightKnee}) {
      const double d = a.angles[static_cast<int>(k)][i].flexion - b.angles[static_cast<int>(k)][j].flexion;
      sum += d * d;
      ++n;
    }
  }
  const double rms = std::sqrt(sum / std::max(1, n));
  std::printf("knee flexion, live vs offline at the same recording time: RMS %.2f deg over %d joint frames\n", rms, n / 2);
  EXPECT_GT(n, 800);
  EXPECT_LT(rms, 2.0);  // measured 0.4-1.0 (the postures' instants follow the arrivals); 1.9 out of step

  // In step, exactly: every device's sample k has the same host time minus recording time (the
  // daemons share the start and the origin, and a paced sample's time is when it was due).
  auto times = [](const std::string& path) {
    std::map<std::string, std::map<int64_t, int64_t>> t;  // channel -> seq -> utime
    io::LcmLogReader log(path);
    io::LogEvent ev;
    while (log.Next(&ev)) {
      if (ev.channel.size() < 5 || ev.channel.compare(ev.channel.size() - 5, 5, "/MARG") != 0) continue;
      marg_sample_t m;
      if (DecodeLcm(&m, ev.data.data(), ev.data.size())) t[ev.channel][m.seq] = m.utime;
    }
    return t;
  };
  const auto lt = times(dir + "/xio_walk.lcmlog"), ot = times(dir + "/import.lcmlog");
  ASSERT_EQ(lt.size(), 7u);
  int64_t lo = INT64_MAX, hi = INT64_MIN, samples = 0;
  for (const auto& [ch, seqs] : lt)
    for (const auto& [seq, u] : seqs) {
      const auto it = ot.at(ch).find(seq);
      ASSERT_NE(it, ot.at(ch).end()) << ch << " " << seq;
      lo = std::min(lo, u - it->second);
      hi = std::max(hi, u - it->second);
      ++samples;
    }
  std::printf("host minus recording time over %lld samples of 7 devices: spread %lld us\n", static_cast<long long>(samples),
              static_cast<long long>(hi - lo));
  EXPECT_GT(samples, 7 * 400);
  EXPECT_LE(hi - lo, 1);  // rounding only
  // The swings in the 7 s window: the same, or one apart where a swing straddles the window's end
  // (the live fusiond's first posture, the window's origin, comes a few samples later on a loaded
  // machine: 3 against 4 once under the sanitizers); the knees below are compared frame by frame.
  EXPECT_NEAR(a.left.swings, b.left.swings, 1);
  EXPECT_NEAR(a.right.swings, b.right.swings, 1);
  EXPECT_NEAR(a.left.knee_peak_max, b.left.knee_peak_max, 3);
  EXPECT_NEAR(a.right.knee_peak_max, b.right.knee_peak_max, 3);
  EXPECT_NEAR(a.left.knee_min, b.left.knee_min, 2);
  EXPECT_NEAR(a.right.knee_min, b.right.knee_min, 2);
  EXPECT_NEAR(a.hinge.left_rotation_rms, b.hinge.left_rotation_rms, 2);
  EXPECT_NEAR(a.hinge.right_rotation_rms, b.hinge.right_rotation_rms, 2);
  EXPECT_NEAR(a.hinge.left_abduction_rms, b.hinge.left_abduction_rms, 2);
}
