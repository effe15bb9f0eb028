// Real recordings through the whole pipeline, as a user runs it: mocap-import (the x-IMU3 GUI
// session of seven devices on a walking person, tests/data/xio_lower_body, MIT; an Xsens trial of
// two sensors, tests/data/xsens_trial, Apache-2.0) -> mocap-replay (fusion, the reference pose
// captured in the standing start, BVH, CSV, a rendered video) -> mocap-gait-eval. The figures are
// then checked from the replay's log with the same library: every sensor against the device's own
// AHRS (a second opinion, not truth) and the joint angles against what a gait has.
//
// Measured (this commit, defaults): x-IMU3, against the on-board AHRS: inclination RMS 0.6-1.1 deg
// (left foot 3.0), heading RMS 0.8-4.6 deg; gait: 8 left / 7 right swings, peak knee flexion in
// swing median 53 / 35 deg, least knee flexion -2.7 / -3.8 deg, hip range per stride 31 / 29 deg,
// 0.93 of consecutive swings alternate; knee axial rotation RMS 8.4 / 6.6 deg (posed from the
// AHRS: 5.6 / 7.8). Xsens: 0.85 / 0.87 deg RMS against the device. The bounds leave room for
// other compilers' last bits, not for a different result.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "../support/process.h"
#include "mocap/io/line_reader.h"
#include "mocap/ops/gait_eval.h"

using namespace mocap;

namespace {

const std::string kBin = MOCAP_BIN_DIR;
const std::string kData = MOCAP_TEST_DATA_DIR;

std::string TempDir() {
  static std::string dir = [] {
    char tmpl[] = "/tmp/mocap_real_recording_test_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return dir;
}

int RunTool(const std::string& tool, const std::vector<std::string>& args, const std::string& log, int expect = 0) {
  const test::Proc p = test::Spawn(kBin + "/" + tool, args, log);
  const int rc = test::Wait(p, 120);
  if (rc != expect) std::printf("%s exited %d:\n%s\n", tool.c_str(), rc, test::Slurp(log).c_str());
  return rc;
}

bool NonEmpty(const std::string& path) {
  try {
    return !io::ReadFile(path).empty();
  } catch (const std::exception&) {
    return false;
  }
}

TEST(RealRecording, XioLowerBodyWalkEndToEnd) {
  const std::string d = TempDir() + "/xio";
  ASSERT_EQ(system(("mkdir -p " + d).c_str()), 0);
  ASSERT_EQ(RunTool("mocap-import", {"--xio", kData + "/xio_lower_body", "-w", "walker", "-o", d + "/walk.lcmlog", "--json",
                                 d + "/import.json", "-q"},
                d + "/import.txt"),
            0);
  ASSERT_EQ(RunTool("mocap-replay", {d + "/walk.lcmlog", "-o", d + "/replay", "--set", "capture_after=1", "--set",
                                 "publish_orientations=true", "--size", "320x180", "-q"},
                d + "/replay.txt"),
            0);
  for (const char* f : {"postures.lcmlog", "postures.csv", "walker.bvh", "replay.mp4", "replay.png", "replay.json"})
    EXPECT_TRUE(NonEmpty(d + "/replay/" + f)) << f;
  ASSERT_EQ(RunTool("mocap-gait-eval", {d + "/replay/postures.lcmlog", "--json", d + "/eval.json", "--plot", d + "/eval.png",
                                    "--csv", d + "/angles.csv"},
                d + "/eval.txt"),
            0);
  for (const char* f : {"eval.json", "eval.png", "angles.csv"}) EXPECT_TRUE(NonEmpty(d + "/" + f)) << f;
  EXPECT_NE(io::ReadFile(d + "/eval.json").find("\"knee_peak_median_deg\""), std::string::npos);

  // The BVH: 100 frames per second of postures, 10 ms apart.
  const std::string bvh = io::ReadFile(d + "/replay/walker.bvh");
  const ops::FusedRecording rec = ops::LoadFusedRecording(d + "/replay/postures.lcmlog", "walker");
  ASSERT_GT(rec.frames.size(), 1500u);
  const size_t frames = 1 + static_cast<size_t>((rec.frames.back().utime - rec.frames.front().utime) / 10000);
  EXPECT_NE(bvh.find("Frames: " + std::to_string(frames) + "\nFrame Time: 0.0100000\n"), std::string::npos);
  EXPECT_NE(bvh.find("JOINT LeftUpLeg"), std::string::npos);
  EXPECT_TRUE(rec.damage.empty());

  const ops::GaitReport g = ops::EvaluateGait(rec.frames, 0, -1);
  ASSERT_GT(g.frames, 1500);
  EXPECT_LT(g.t_from, 1.5);  // captured in the standing start

  // Every sensor against its device's AHRS, one constant alignment each.
  const int64_t t0 = rec.frames.front().utime;
  const int64_t from = t0 + static_cast<int64_t>(g.t_from * 1e6), to = t0 + static_cast<int64_t>(g.t_to * 1e6);
  int segments = 0;
  double heading_sum = 0;
  for (Segment s : {Segment::kPelvis, Segment::kLeftThigh, Segment::kLeftShank, Segment::kLeftFoot, Segment::kRightThigh,
                    Segment::kRightShank, Segment::kRightFoot}) {
    const auto a = ops::CompareWithReference(s, rec.pairs[static_cast<int>(s)], from, to, t0);
    ASSERT_TRUE(a.has_value()) << SegmentName(s);
    EXPECT_GT(a->pairs, 800) << SegmentName(s);
    EXPECT_LT(a->inclination_rms_deg, 4.0) << SegmentName(s);
    EXPECT_LT(a->heading_rms_deg, 7.0) << SegmentName(s);
    heading_sum += a->heading_rms_deg;
    ++segments;
  }
  EXPECT_EQ(segments, 7);
  EXPECT_LT(heading_sum / segments, 3.5);

  // The joint angles a gait has.
  for (const auto& [name, l] : {std::pair<const char*, const ops::LegGait*>{"left", &g.left}, {"right", &g.right}}) {
    EXPECT_GE(l->swings, 6) << name;
    EXPECT_GT(l->knee_peak_median, 28) << name;  // swing knee flexion
    EXPECT_LT(l->knee_peak_median, 70) << name;
    EXPECT_GT(l->knee_min, -8) << name;          // no hyperextension beyond a few degrees
    EXPECT_GT(l->hip_range_median, 20) << name;  // hip flexion/extension per stride
    EXPECT_LT(l->hip_range_median, 45) << name;
    EXPECT_GT(l->hip_flexion_max_median, 10) << name;
    EXPECT_LT(l->hip_extension_max_median, 0) << name;
  }
  EXPECT_GE(g.alternation, 0.8);  // the legs alternate
  // The knees stay close to hinges, as close as when posed from the devices' AHRS.
  const ops::GaitReport gr = ops::EvaluateGait(ops::PoseFromReference(rec), 0, -1, {}, t0);
  ASSERT_GT(gr.frames, 1500);
  EXPECT_LT(g.hinge.left_rotation_rms, gr.hinge.left_rotation_rms + 4.5);
  EXPECT_LT(g.hinge.right_rotation_rms, gr.hinge.right_rotation_rms + 4.5);
  EXPECT_LT(g.hinge.left_abduction_rms, 7);
  EXPECT_LT(g.hinge.right_abduction_rms, 8);
  std::printf("x-IMU3 walk: swings %d/%d, knee peak %.1f/%.1f deg, knee min %.1f/%.1f, hip range %.1f/%.1f, "
              "alternation %.2f, knee rotation RMS %.1f/%.1f (AHRS %.1f/%.1f)\n",
              g.left.swings, g.right.swings, g.left.knee_peak_median, g.right.knee_peak_median, g.left.knee_min,
              g.right.knee_min, g.left.hip_range_median, g.right.hip_range_median, g.alternation,
              g.hinge.left_rotation_rms, g.hinge.right_rotation_rms, gr.hinge.left_rotation_rms,
              gr.hinge.right_rotation_rms);
}

TEST(RealRecording, XsensTrialEndToEnd) {
  const std::string d = TempDir() + "/xsens";
  ASSERT_EQ(system(("mkdir -p " + d).c_str()), 0);
  // Not mapped: refused, naming the devices.
  EXPECT_EQ(RunTool("mocap-import", {"--xsens", kData + "/xsens_trial/MT_012005D6_031-000", "-o", d + "/x.lcmlog", "-q"},
                d + "/unmapped.txt", 2),
            2);
  EXPECT_NE(test::Slurp(d + "/unmapped.txt").find("00B421AF"), std::string::npos);
  const std::string map = d + "/trial.map";
  io::WriteFile(map, "# which sensor is where\n00B421AF = pelvis\n_00B4227B = torso_imu\n");
  ASSERT_EQ(RunTool("mocap-import", {"--xsens", kData + "/xsens_trial/MT_012005D6_031-000", "--map", map, "-w", "xs", "-o",
                                 d + "/x.lcmlog", "-q"},
                d + "/import.txt"),
            0);
  ASSERT_EQ(RunTool("mocap-replay", {d + "/x.lcmlog", "-o", d + "/replay", "--set", "capture_after=1", "--set",
                                 "publish_orientations=true", "--no-render", "-q"},
                d + "/replay.txt"),
            0);
  const ops::FusedRecording rec = ops::LoadFusedRecording(d + "/replay/postures.lcmlog", "");
  EXPECT_EQ(rec.wearer, "xs");
  ASSERT_GT(rec.frames.size(), 3000u);
  const int64_t t0 = rec.frames.front().utime;
  for (Segment s : {Segment::kPelvis, Segment::kChest}) {
    const auto a = ops::CompareWithReference(s, rec.pairs[static_cast<int>(s)], t0 + 1500000, rec.frames.back().utime, t0);
    ASSERT_TRUE(a.has_value()) << SegmentName(s);
    EXPECT_GT(a->pairs, 3000);
    EXPECT_LT(a->rms_deg, 2.0) << SegmentName(s);  // measured 0.85 / 0.87
  }
}

}  // namespace
