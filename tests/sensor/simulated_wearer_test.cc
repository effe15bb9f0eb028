// The simulated wearer: the gait cycle, the timeline, the path, and that the sensor motions, the
// truth and the root agree with each other.
#include "mocap/simulation/simulated_wearer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mocap/body/joint_angles.h"
#include "mocap/io/line_reader.h"

using namespace mocap;
using namespace mocap::sensor;
using namespace mocap::simulation;

namespace {

const BvhClip& Clip(const char* name) {
  static BvhClip walk = ParseBvh(io::ReadFile(std::string(MOCAP_SENSOR_DATA_DIR) + "/bvh/02_01.bvh"));
  static BvhClip run = ParseBvh(io::ReadFile(std::string(MOCAP_SENSOR_DATA_DIR) + "/bvh/09_01.bvh"));
  return std::string(name) == "walk" ? walk : run;
}

double Deg(double r) { return r * 180 / M_PI; }

WearerScript Script(double heading, double radius) {
  WearerScript s;
  s.start_W = {10, -4, 0};
  s.heading = heading;
  s.turn_radius = radius;
  s.stand_s = 3;
  s.transition_s = 2;
  s.gait_s = 20;
  return s;
}

}  // namespace

TEST(GaitCycle, WalkAndRunHaveMatchingEnds) {
  const GaitCycle w = FindGaitCycle(Clip("walk"), 0.9, 1.4);
  const GaitCycle r = FindGaitCycle(Clip("run"), 0.55, 0.9);
  EXPECT_GE(w.frames * Clip("walk").frame_time, 0.9);
  EXPECT_LE(w.frames * Clip("walk").frame_time, 1.4);
  EXPECT_LT(w.mismatch_deg, 3.0);
  EXPECT_LT(r.mismatch_deg, 4.0);
  EXPECT_THROW(FindGaitCycle(Clip("run"), 2.0, 3.0), std::invalid_argument);
}

TEST(SimulatedWearer, StandsInItsStandingPostureFacingItsHeading) {
  for (const char* posture : {"zero", "neutral", "6 9 -1 20"}) {
    WearerScript sc = Script(0.7, 0);
    sc.standing = body::StandingPosture::Parse(posture);
    const SimulatedWearer w(Clip("walk"), sc, 0.9, 1.4);
    const Quat facing = FromAxisAngle({0, 0, 1}, 0.7);
    const body::SegmentArray pose = sc.standing.Pose();
    for (double t : {0.0, 1.0, 2.99}) {
      const auto q = w.Truth(t);
      for (int i = 0; i < kNumSegments; ++i)
        EXPECT_LT(Deg(AngleBetween(q[i], facing * pose[i])), 1e-9) << posture << " " << i << " at " << t;
      // The joint angles of the truth are the posture's.
      const body::JointAngles knee = body::ComputeJointAngles(body::Joint::kLeftKnee, q[static_cast<int>(Segment::kLeftThigh)],
                                                              q[static_cast<int>(Segment::kLeftShank)]);
      EXPECT_NEAR(knee.flexion, sc.standing.knee_flexion, 1e-6) << posture;
      const body::JointAngles hip = body::ComputeJointAngles(body::Joint::kRightHip, q[static_cast<int>(Segment::kPelvis)],
                                                             q[static_cast<int>(Segment::kRightThigh)]);
      EXPECT_NEAR(hip.flexion, sc.standing.hip_flexion, 1e-6) << posture;
      const body::JointAngles ankle = body::ComputeJointAngles(body::Joint::kLeftAnkle, q[static_cast<int>(Segment::kLeftShank)],
                                                               q[static_cast<int>(Segment::kLeftFoot)]);
      EXPECT_NEAR(ankle.flexion, sc.standing.ankle_dorsiflexion, 1e-6) << posture;
      const body::JointAngles elbow = body::ComputeJointAngles(body::Joint::kRightElbow, q[static_cast<int>(Segment::kRightUpperArm)],
                                                               q[static_cast<int>(Segment::kRightForearm)]);
      EXPECT_NEAR(elbow.flexion, sc.standing.elbow_flexion, 1e-6) << posture;
      EXPECT_NEAR(w.Root(t).x, 10, 1e-12);
      EXPECT_NEAR(w.Root(t).y, -4, 1e-12);
      EXPECT_LT(w.Root(t).z, -0.8);  // the hips are above the ground
    }
  }
  EXPECT_THROW(body::StandingPosture::Parse("3 5 2"), std::invalid_argument);
  EXPECT_THROW(body::StandingPosture::Parse("3 5 2 90"), std::invalid_argument);
}

TEST(SimulatedWearer, MotionIsContinuousThroughTheTimeline) {
  for (const char* gait : {"walk", "run"}) {
    const SimulatedWearer w(Clip(gait), Script(0, 8), gait[0] == 'w' ? 0.9 : 0.55, gait[0] == 'w' ? 1.4 : 0.9);
    double worst = 0, worst_root = 0;
    auto prev = w.Truth(0);
    Vec3 prev_root = w.Root(0);
    for (double t = 0.005; t < 15; t += 0.005) {
      const auto q = w.Truth(t);
      for (int i = 0; i < kNumSegments; ++i) worst = std::max(worst, Deg(AngleBetween(q[i], prev[i])));
      worst_root = std::max(worst_root, Norm(w.Root(t) - prev_root));
      prev = q;
      prev_root = w.Root(t);
    }
    // 5 ms steps: a foot swings at up to ~1000 deg/s in a run (5 deg), the body moves at 3.5 m/s
    // (1.8 cm). A seam or a jump between the parts of the timeline would show as much more.
    EXPECT_LT(worst, gait[0] == 'w' ? 4.0 : 7.0) << gait;
    EXPECT_LT(worst_root, gait[0] == 'w' ? 0.012 : 0.03) << gait;
  }
}

TEST(SimulatedWearer, FollowsTheStraightPathAtTheGaitsSpeed) {
  const SimulatedWearer w(Clip("walk"), Script(M_PI / 2, 0), 0.9, 1.4);  // facing east
  EXPECT_GT(w.speed(), 0.9);
  EXPECT_LT(w.speed(), 1.6);
  const double t = w.gait_start() + 10 * w.cycle().frames * w.gait().frame_time;  // ten cycles in (and the
  // speed-up before: 0.15 of the transition of gait time)
  const Vec3 p = w.Root(t);
  const double expected = 0.35 * w.speed() * 2 + 10 * w.speed() * w.cycle().frames * w.gait().frame_time;
  EXPECT_NEAR(p.y - (-4), expected, 0.02);  // east along the path
  EXPECT_NEAR(p.x, 10, 0.15);               // the hips sway sideways, a few cm
  // The pelvis faces the way it walks (its forward axis, averaged over a cycle).
  Vec3 fwd;
  for (int k = 0; k < w.cycle().frames; ++k)
    fwd += Rotate(w.SegmentTruth(Segment::kPelvis, t + k * w.gait().frame_time), {1, 0, 0});
  EXPECT_LT(Deg(std::abs(std::atan2(fwd.y, fwd.x) - M_PI / 2)), 15);
}

TEST(SimulatedWearer, CirclesAroundTheCentre) {
  const double R = -10;  // turning left
  const SimulatedWearer w(Clip("run"), Script(0, R), 0.55, 0.9);
  const Vec3 centre{10, -4 + R, 0};  // left of a wearer facing north
  for (double t = w.gait_start(); t < 20; t += 0.37) {
    const Vec3 p = w.Root(t);
    EXPECT_NEAR(std::hypot(p.x - centre.x, p.y - centre.y), std::abs(R), 0.2) << t;
  }
  // It goes round: after a quarter circle the wearer runs west.
  const double quarter = w.gait_start() + (0.5 * M_PI * std::abs(R) - 0.5 * w.speed() * 2) / w.speed();
  const Vec3 v = w.RootVelocity(quarter);
  EXPECT_LT(v.y, -0.8 * w.speed());
}

TEST(SimulatedWearer, SensorMotionAgreesWithTheTruth) {
  const SimulatedWearer w(Clip("walk"), Script(0.3, 15), 0.9, 1.4);
  const Quat mount = Normalized(Quat{0.3, -0.5, 0.7, 0.2});
  for (Segment s : {Segment::kPelvis, Segment::kRightForearm, Segment::kLeftShank}) {
    const auto m = w.SensorMotion(s, mount);
    for (double t : {1.0, 3.5, 4.9, 5.0, 6.2, 11.33, 19.0}) {
      const Quat q_expected = w.SegmentTruth(s, t) * mount;
      EXPECT_LT(Deg(AngleBetween(m->At(t).q_WS, q_expected)), 1e-6) << SegmentName(s) << " " << t;
    }
    // The body rate is the derivative of the orientation (in the sensor frame).
    for (double t : {4.0021, 7.013, 13.5037}) {  // inside frame intervals (the rate is constant across one)
      const double h = 1e-4;
      const Quat a = m->At(t - h).q_WS, b = m->At(t + h).q_WS;
      const Vec3 w_fd = (1.0 / (2 * h)) * ToRotationVector(Conj(a) * b);
      EXPECT_LT(Norm(w_fd - m->At(t).w_S), 0.05 + 0.02 * Norm(w_fd)) << SegmentName(s) << " " << t;
    }
  }
}

TEST(SimulatedWearer, SameScriptSameMotion) {
  const SimulatedWearer a(Clip("run"), Script(1, 6), 0.55, 0.9), b(Clip("run"), Script(1, 6), 0.55, 0.9);
  for (double t : {0.5, 5.5, 9.25}) {
    EXPECT_EQ(a.Root(t).x, b.Root(t).x);
    EXPECT_EQ(a.Truth(t)[7].w, b.Truth(t)[7].w);
  }
  WearerScript bad = Script(0, 0.5);
  EXPECT_THROW(SimulatedWearer(Clip("run"), bad, 0.55, 0.9), std::invalid_argument);
}

namespace mocap::sensor {
namespace {

// The 15-segment body fitted to a CMU skeleton keeps every length of the chain it replaces: its
// upright stature (head top over the toes) is the clip's own (frame 0, the T-pose), within 1.5 cm;
// before the trunk chain was kept (chest from Spine1, head from Head, legs at the Hips joint) it
// was 25-28 cm short.
TEST(SimulatedWearer, TheFittedBodyKeepsTheClipsStature) {
  for (const char* gait : {"walk", "run"}) {
    const SimulatedWearer w(Clip(gait), Script(0, 0), gait[0] == 'w' ? 0.9 : 0.55, gait[0] == 'w' ? 1.4 : 0.9);
    const body::BodyModel body(w.fit().dims);
    body::SegmentArray q;
    q.fill(Quat::Identity());
    const body::Joints j = body.Forward(q, {0, 0, 0});
    const double toe = std::max(j.outboard[static_cast<int>(Segment::kLeftFoot)].z, j.outboard[static_cast<int>(Segment::kRightFoot)].z);
    const double stature = toe - j.outboard[static_cast<int>(Segment::kHead)].z;
    std::printf("%s: fitted body %.3f m, the clip's person %.3f m, hip drop %.3f m\n", gait, stature, w.clip_stature(),
                w.fit().dims.hip_drop);
    EXPECT_GT(w.clip_stature(), 1.3) << gait;
    EXPECT_NEAR(stature, w.clip_stature(), 0.015) << gait;
    EXPECT_GT(w.fit().dims.hip_drop, 0.05) << gait;  // CMU's Hips joint sits ~10 cm above the hip joints
  }
}

}  // namespace
}  // namespace mocap::sensor

namespace {
// The horizontal speed of each contact point (body::ContactPoints of the truth) while it is the
// lowest, within 1 cm of the ground and slower than 0.5 m/s, over the gait: its median and 90th
// percentile, cm/s.
std::pair<double, double> StandingContactSpeed(const SimulatedWearer& w) {
  const body::BodyModel body(w.fit().dims);
  auto points = [&](double t) { const auto q = w.Truth(t); return body::ContactPoints(body, q, body.Forward(q, w.Root(t))); };
  std::vector<double> v;
  const double dt = 0.01;
  for (double t = w.gait_start() + 1; t < w.gait_start() + 15; t += dt) {
    const auto a = points(t - 0.5 * dt), b = points(t + 0.5 * dt), c = points(t);
    double low = 1e9;
    for (const Vec3& p : c) low = std::min(low, -p.z);
    for (size_t k = 0; k < c.size(); ++k)
      if (-c[k].z < low + 0.002 && -c[k].z < 0.01) {
        const double speed = std::hypot(b[k].x - a[k].x, b[k].y - a[k].y) / dt;
        if (speed < 0.5) v.push_back(100 * speed);  // (faster: a heel landing, a toe leaving)
      }
  }
  std::sort(v.begin(), v.end());
  if (v.empty()) return {NAN, NAN};
  return {v[v.size() / 2], v[static_cast<size_t>(0.9 * (v.size() - 1))]};
}
}  // namespace

// A standing foot does not slide: the clip's own stance slide (marker and retargeting error) is
// taken out of the simulated root's path (ClipStanceSlide), so the truth's lowest contact point
// stands still; and the slide removed is the few percent the clip has.
TEST(SimulatedWearer, TheStandingFootDoesNotSlide) {
  for (const char* gait : {"walk", "run"}) {
    const bool walk = gait[0] == 'w';
    const SimulatedWearer w(Clip(gait), Script(0.3, walk ? 0 : 40), walk ? 0.9 : 0.55, walk ? 1.4 : 0.9);
    const auto [median, p90] = StandingContactSpeed(w);
    std::printf("%s: the standing contact point's speed median %.2f cm/s, p90 %.2f cm/s, gait speed %.3f m/s\n", gait,
                median, p90, w.speed());
    // (A run's stance is short and begins and ends on a fast heel and toe: its tail is those.)
    EXPECT_LT(median, walk ? 1.0 : 2.5) << gait;
    if (walk) {
      EXPECT_LT(p90, 5.0) << gait;
    }
    // The slide removed: a few percent of the cycle's travel.
    const GaitCycle c = FindGaitCycle(Clip(gait), walk ? 0.9 : 0.55, walk ? 1.4 : 0.9);
    const double floor = ClipStanceHeight(Clip(gait), w.fit(), c.first, c.first + c.frames);
    const auto slide = ClipStanceSlide(Clip(gait), w.fit(), c.first, c.frames, floor);
    const double removed = std::hypot(slide.back().x, slide.back().y);
    const double travel = w.speed() * c.frames * Clip(gait).frame_time;
    std::printf("%s: slide removed %.3f m per cycle of %.3f m\n", gait, removed, travel);
    EXPECT_GT(removed, 0.005 * travel) << gait;
    EXPECT_LT(removed, 0.1 * travel) << gait;
  }
}
