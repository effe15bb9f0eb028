// BVH export round trip: postures -> BVH text -> the BVH parser and forward kinematics give the
// same joint positions and segment orientations back.
#include "mocap/fusion/posture_export.h"

#include <gtest/gtest.h>

#include <random>

#include "mocap/fusion/body_model.h"
#include "mocap/sensor/bvh.h"

namespace mocap::fusion {
namespace {

std::vector<PostureFrame> RandomPostures(int n) {
  const BodyModel body(BodyDimensions::FromHeight(1.8));
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 1);
  std::vector<PostureFrame> out;
  for (int k = 0; k < n; ++k) {
    SegmentArray q;
    for (auto& x : q) x = Normalized(Quat{4 + g(rng), g(rng), g(rng), g(rng)});  // within ~30 deg of identity
    q[0] = FromEulerZYX({0.3 * k, 0.1, -0.05}) * q[0];                         // turning
    const Joints j = body.Forward(q, {0.5 * k, -0.2 * k, -0.95});
    PostureFrame f;
    f.utime = 1000000 + 10000 * k;
    f.q_WS = q;
    f.inboard = j.inboard;
    f.outboard = j.outboard;
    out.push_back(f);
  }
  return out;
}

TEST(PostureExport, BvhRoundTripGivesThePosesBack) {
  const auto frames = RandomPostures(20);
  const std::string text = WriteBvh(frames, 0.01);
  const sensor::BvhClip clip = sensor::ParseBvh(text);
  ASSERT_EQ(clip.frames.size(), frames.size());
  EXPECT_EQ(clip.num_channels, 6 + 14 * 3);
  EXPECT_NEAR(clip.frame_time, 0.01, 1e-9);
  for (size_t k = 0; k < frames.size(); ++k) {
    const auto pose = sensor::ForwardKinematics(clip, static_cast<int>(k), 0.01);  // cm
    for (int i = 0; i < kNumSegments; ++i) {
      const std::string name(SegmentName(static_cast<Segment>(i)));
      const int j = clip.Find(name), e = clip.Find(name + "_end");
      ASSERT_GE(j, 0);
      ASSERT_GE(e, 0);
      // 4 decimals of a cm and 5 of a degree in the text: < 0.1 mm over a 1.8 m chain.
      EXPECT_LT(Norm(pose[j].p_W - frames[k].inboard[i]), 1e-4) << name << " frame " << k;
      EXPECT_LT(Norm(pose[e].p_W - frames[k].outboard[i]), 1e-4) << name << "_end frame " << k;
      EXPECT_LT(AngleBetween(pose[j].q_WJ, frames[k].q_WS[i]), 1e-5) << name;
    }
  }
}

TEST(PostureExport, CsvHasOneRowPerSegment) {
  const auto frames = RandomPostures(2);
  const std::string csv = PostureCsvHeader() + PostureCsvRows("alice", frames[0]) + PostureCsvRows("alice", frames[1]);
  size_t lines = 0;
  for (char c : csv) lines += c == '\n';
  EXPECT_EQ(lines, 1u + 2u * kNumSegments);
  EXPECT_NE(csv.find("1000000,alice,pelvis,0,"), std::string::npos);
  EXPECT_THROW(WriteBvh({}, 0.01), std::invalid_argument);
}

}  // namespace
}  // namespace mocap::fusion
