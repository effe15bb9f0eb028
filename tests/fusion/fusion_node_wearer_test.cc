// mocap-fusiond's node with a whole simulated wearer's 15 sensors (true readings with white
// noise, random mountings) handed over as the daemons publish them: the capture of the neutral
// standing posture, the functional calibration of the knees, and the root from the body.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "fusion/node_test_support.h"
#include "fusion_node.h"
#include "mocap/body/joint_angles.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/io/line_reader.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/sensor/simulator.h"
#include "mocap/simulation/simulated_wearer.h"

namespace mocap::fusion {
namespace {

using test::Hand;
using test::TestClock;

struct WalkResult {
  double knee_rotation_rms = 0, knee_flexion_rms = 0;  // deg, while walking (after the calibration)
  double stance_height_p95_cm = 0;
  double root_z_range_cm = 0;  // the root's height, max - min, while walking
  int64_t postures = 0;
};

// stall_at >= 0: from then for 0.12 s every sensor but the right thigh's is held back, then all
// arrive at once (a starved machine), while the node's ticks go on.
WalkResult Walk(const body::StandingPosture& standing, const std::string& functional_calibration, double stall_at = -1) {
  static const sensor::BvhClip clip = sensor::ParseBvh(io::ReadFile(std::string(MOCAP_SENSOR_DATA_DIR) + "/bvh/02_01.bvh"));
  simulation::WearerScript script;
  script.start_W = {2, 1, 0};
  script.heading = 0.3;
  script.turn_radius = 10;
  script.stand_s = 3;
  script.transition_s = 2;
  script.gait_s = 20;
  script.standing = standing;
  const simulation::SimulatedWearer w(clip, script, 0.9, 1.4);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0, 1);
  std::vector<std::unique_ptr<sensor::Motion>> motions;
  std::vector<std::unique_ptr<sensor::MargSimulator>> sims;
  for (int i = 0; i < kNumSegments; ++i) {
    motions.push_back(w.SensorMotion(static_cast<Segment>(i), Normalized(Quat{n01(rng), n01(rng), n01(rng), n01(rng)})));
    sensor::SimulatorConfig c;
    c.errors = sensor::ErrorModel::Ideal();
    sims.push_back(std::make_unique<sensor::MargSimulator>(*motions.back(), c));
  }
  lcm::LCM lcm("memq://");
  FusionConfig cfg;
  cfg.declination_deg = sensor::SiteField{}.declination_deg;
  cfg.capture_heading_deg = script.heading * 180 / M_PI;
  cfg.wearers = {"ann"};
  for (int i = 0; i < kNumSegments; ++i)
    cfg.Set("wearer.ann.length." + std::string(SegmentName(static_cast<Segment>(i))), std::to_string(w.fit().dims.length[i]), "test");
  cfg.Set("wearer.ann.hip_half_width", std::to_string(w.fit().dims.hip_half_width), "test");
  cfg.Set("wearer.ann.shoulder_half_width", std::to_string(w.fit().dims.shoulder_half_width), "test");
  cfg.Set("wearer.ann.foot_drop", std::to_string(w.fit().dims.foot_drop), "test");
  cfg.Set("wearer.ann.hip_drop", std::to_string(w.fit().dims.hip_drop), "test");
  cfg.Set("functional_calibration", functional_calibration, "test");
  cfg.Set("functional_calibration_seconds", "4", "test");
  cfg.Validate();
  TestClock clock;
  FusionNode node(cfg, &lcm, &clock);
  std::vector<body_posture_t> postures;
  node.SetSink([&](const std::string& ch, const void* data, int n) {
    if (ch != channels::Posture("ann")) return;
    body_posture_t m;
    if (m.decode(data, 0, n) == n) postures.push_back(m);
  });
  const int64_t epoch = clock.Wall();
  const double t_end = script.stand_s + script.transition_s + 12;
  marg_sample_t m;
  m.wearer = "ann";
  std::vector<std::pair<std::string, marg_sample_t>> held;
  for (long k = 0; k / 100.0 <= t_end; ++k) {
    const double t = k / 100.0;
    clock.t = static_cast<int64_t>(std::llround(t * 1e6)) + 300;
    const int64_t ut = epoch + static_cast<int64_t>(std::llround(t * 1e6));
    if (!held.empty() && t >= stall_at + 0.12) {  // the held samples arrive, in order, before the next
      for (const auto& [ch, x] : held) Hand(node, ch, x);
      held.clear();
    }
    for (int i = 0; i < kNumSegments; ++i) {
      const auto x = sims[static_cast<size_t>(i)]->TruthAt(t);
      const Vec3 g = k == 0 ? x.gyro : 100.0 * ToRotationVector(Conj(motions[static_cast<size_t>(i)]->At(t - 0.01).q_WS) * x.motion.q_WS);
      m.utime = ut;
      m.seq = k;
      m.segment = static_cast<int8_t>(i);
      m.sensor_id = "ann-" + std::string(SegmentName(static_cast<Segment>(i)));
      for (int a = 0; a < 3; ++a) {
        m.gyro[a] = g[a] + 0.005 * n01(rng);
        m.accel[a] = x.specific_force[a] + 0.02 * n01(rng);
        m.mag[a] = x.field[a] + 0.1 * n01(rng);
      }
      m.temperature = 25;
      m.flags = 0;
      const bool stalled = stall_at >= 0 && t >= stall_at && t < stall_at + 0.12 && static_cast<Segment>(i) != Segment::kRightThigh;
      if (stalled)
        held.emplace_back(channels::Marg("ann", static_cast<Segment>(i)), m);
      else
        Hand(node, channels::Marg("ann", static_cast<Segment>(i)), m);
    }

    if (k == 200) {
      command_t c;
      c.utime = ut;
      c.command_id = 1;
      c.wearer = "ann";
      c.command = command_t::CMD_CAPTURE_REFERENCE_POSE;
      c.argument = std::to_string(cfg.capture_heading_deg);
      Hand(node, channels::Command(), c);
    }
    node.Advance();
  }
  WalkResult r;
  r.postures = static_cast<int64_t>(postures.size());
  double zmin = 1e9, zmax = -1e9;
  for (const body_posture_t& p : postures)
    if ((p.utime - epoch) * 1e-6 > w.gait_start() + 1 && std::isfinite(p.p_w_root[2])) {
      zmin = std::min(zmin, p.p_w_root[2]);
      zmax = std::max(zmax, p.p_w_root[2]);
    }
  r.root_z_range_cm = 100 * (zmax - zmin);
  double rot = 0, flex = 0;
  long n = 0;
  std::vector<double> heights;
  for (const body_posture_t& p : postures) {
    const double t = (p.utime - epoch) * 1e-6;
    if (t < w.gait_start() + 1 + 4) continue;  // the calibration's 4 s, then scored
    const body::SegmentArray tq = w.Truth(t);
    body::SegmentArray q;
    for (int i = 0; i < kNumSegments; ++i) q[i] = Normalized(Quat{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]});
    for (body::Joint j : {body::Joint::kLeftKnee, body::Joint::kRightKnee}) {
      const int a = static_cast<int>(body::JointParent(j)), b = static_cast<int>(body::JointChild(j));
      const body::JointAngles e = body::ComputeJointAngles(j, q[a], q[b]), tr = body::ComputeJointAngles(j, tq[a], tq[b]);
      rot += (e.rotation - tr.rotation) * (e.rotation - tr.rotation);
      flex += (e.flexion - tr.flexion) * (e.flexion - tr.flexion);
      ++n;
    }
    // The feet: the lower of each foot's contact points against the ground (z = 0) while standing on it.
    if (p.flags & body_posture_t::FLAG_LEFT_CONTACT) {
      const int f = static_cast<int>(Segment::kLeftFoot);
      heights.push_back(100 * std::fabs(std::max(p.p_w_outboard[f][2], p.p_w_inboard[f][2] + w.fit().dims.foot_drop)));
    }
  }
  r.knee_rotation_rms = std::sqrt(rot / std::max(1L, n));
  r.knee_flexion_rms = std::sqrt(flex / std::max(1L, n));
  std::sort(heights.begin(), heights.end());
  r.stance_height_p95_cm = heights.empty() ? NAN : heights[static_cast<size_t>(0.95 * static_cast<double>(heights.size() - 1))];
  return r;
}

// The sensors stall for 0.12 s mid-walk (all but one: the ticks' postures hold the late segments,
// marked by their age), then their samples arrive at once, in order (a starved machine, a radio
// link that buffers): the orientations, the root's height and the stance feet are as without.
TEST(FusionNodeWearer, AStallOfTheSensorsDoesNotThrowTheRootOffTheGround) {
  const WalkResult calm = Walk(body::StandingPosture::Neutral(), "", -1);
  const WalkResult stall = Walk(body::StandingPosture::Neutral(), "", 10.1);
  std::printf("root height range while walking: %.2f cm calm, %.2f cm with a stall; knee flexion RMS %.2f / %.2f deg; stance feet p95 %.2f / %.2f cm\n",
              calm.root_z_range_cm, stall.root_z_range_cm, calm.knee_flexion_rms, stall.knee_flexion_rms,
              calm.stance_height_p95_cm, stall.stance_height_p95_cm);
  EXPECT_LT(stall.root_z_range_cm, calm.root_z_range_cm + 3.0);
  EXPECT_LT(stall.stance_height_p95_cm, calm.stance_height_p95_cm + 1.0);
  EXPECT_LT(stall.knee_flexion_rms, calm.knee_flexion_rms + 0.5);
}

TEST(FusionNodeWearer, TheKneesFunctionalCalibrationCorrectsAStandingRotation) {
  body::StandingPosture st = body::StandingPosture::Neutral();
  st.knee_rotation = 10;  // shanks turned 10 deg against the thighs while the capture assumed 0
  const WalkResult plain = Walk(st, ""), calibrated = Walk(st, "knees");
  std::printf("knee rotation RMS %.2f deg (flexion %.2f) after the capture alone, %.2f deg (flexion %.2f) with the knees' "
              "functional calibration; %lld postures\n",
              plain.knee_rotation_rms, plain.knee_flexion_rms, calibrated.knee_rotation_rms, calibrated.knee_flexion_rms,
              static_cast<long long>(calibrated.postures));
  EXPECT_GT(calibrated.postures, 1500);
  EXPECT_GT(plain.knee_rotation_rms, 8);
  EXPECT_LT(calibrated.knee_rotation_rms, 1.5);
  EXPECT_LT(calibrated.knee_flexion_rms, plain.knee_flexion_rms + 0.5);
}

TEST(FusionNodeWearer, TheNeutralCaptureOfTheNeutralStanderAndFeetOnTheGround) {
  const WalkResult r = Walk(body::StandingPosture::Neutral(), "");
  std::printf("neutral stander, neutral capture: knee flexion RMS %.2f deg, rotation %.2f deg; the standing foot within %.2f cm "
              "of the ground (p95)\n", r.knee_flexion_rms, r.knee_rotation_rms, r.stance_height_p95_cm);
  EXPECT_LT(r.knee_flexion_rms, 1.5);
  EXPECT_LT(r.knee_rotation_rms, 1.5);
  EXPECT_LT(r.stance_height_p95_cm, 3.0);  // the root from the body: the standing foot on the ground
}

}  // namespace
}  // namespace mocap::fusion
