// The fusion node in-process with injected faults: two wearers, duplicates, an out-of-order and an
// undecodable message, a sequence gap, a sensor that stops and comes back, and the reference-pose
// command. Driven by a virtual clock (NodeClock): messages are handed to the node with Deliver and
// its output read from memq://, so the figures are exact whatever the machine's load.
#include "fusion_node.h"
#include "fusion/node_test_support.h"
#include "support/process.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <fstream>
#include <random>

#include "mocap/body_posture_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/root_fix_t.hpp"
#include "mocap/segment_orientation_t.hpp"
#include "mocap/wearer_health_t.hpp"

namespace mocap::fusion {
namespace {

struct Sink {
  std::map<std::string, std::vector<body_posture_t>> postures;
  std::map<std::string, std::vector<wearer_health_t>> health;
  std::vector<command_ack_t> acks;
  void Posture(const lcm::ReceiveBuffer*, const std::string&, const body_posture_t* p) { postures[p->wearer].push_back(*p); }
  void Health(const lcm::ReceiveBuffer*, const std::string&, const wearer_health_t* h) { health[h->wearer].push_back(*h); }
  void Ack(const lcm::ReceiveBuffer*, const std::string&, const command_ack_t* a) { acks.push_back(*a); }
};

using test::Hand;
using test::TestClock;

// Advances the clock by dt_us in 1 ms steps, running the node's timers and reading its output.
void RunFor(FusionNode& node, TestClock& clock, lcm::LCM& lcm, int64_t dt_us) {
  for (int64_t end = clock.t + dt_us; clock.t < end;) {
    clock.t = std::min(end, clock.t + 1000);
    node.Advance();
    while (lcm.handleTimeout(0) > 0) {
    }
  }
}

struct Sensor {
  std::string wearer;
  Segment seg;
  Quat mount;  // sensor in the segment frame; the wearer stands in the reference pose (facing north)
  int64_t seq = 0;
};

marg_sample_t Sample(const Sensor& s, int64_t seq, int64_t utime) {
  const Vec3 field{20, 1, 45};
  marg_sample_t m;
  m.utime = utime;
  m.seq = seq;
  m.sensor_id = s.wearer + "-" + std::string(SegmentName(s.seg));
  m.wearer = s.wearer;
  m.segment = static_cast<int8_t>(s.seg);
  const Vec3 a = RotateInverse(s.mount, {0, 0, -9.81}), b = RotateInverse(s.mount, field);
  for (int i = 0; i < 3; ++i) {
    m.gyro[i] = 0;
    m.accel[i] = a[i];
    m.mag[i] = b[i];
  }
  m.temperature = 25;
  m.flags = 0;
  return m;
}

TEST(FusionNode, ManyWearersWithInjectedFaults) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  cfg.rate_hz = 100;
  cfg.stale_timeout = 0.25;
  TestClock clock;
  FusionNode node(cfg, &lcm, &clock);
  Sink sink;
  lcm.subscribe("MOCAP/[^/]+/POSTURE", &Sink::Posture, &sink);
  lcm.subscribe("MOCAP/[^/]+/HEALTH", &Sink::Health, &sink);
  lcm.subscribe("MOCAP/CMD_ACK", &Sink::Ack, &sink);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  auto mount = [&] { return Normalized(Quat{n(rng), n(rng), n(rng), n(rng)}); };
  std::vector<Sensor> sensors = {{"alice", Segment::kRightUpperArm, mount()}, {"alice", Segment::kRightForearm, mount()},
                                 {"alice", Segment::kRightHand, mount()},     {"bob", Segment::kPelvis, mount()},
                                 {"bob", Segment::kLeftThigh, mount()}};
  std::vector<std::pair<int, int8_t>> thigh_states;  // step, l_thigh state in bob's newest posture
  body_posture_t bob_at_150;
  for (int step = 0; step < 300; ++step) {
    const int64_t now = clock.Wall();
    for (auto& s : sensors) {
      if (s.wearer == "bob" && s.seg == Segment::kLeftThigh && step >= 150 && step < 200) continue;  // stops
      if (s.wearer == "bob" && s.seg == Segment::kPelvis && step == 80) s.seq += 3;                  // 3 lost
      const marg_sample_t m = Sample(s, s.seq++, now);
      Hand(node, channels::Marg(s.wearer, s.seg), m);
      if (s.wearer == "alice" && s.seg == Segment::kRightForearm) {
        if (step == 50) Hand(node, channels::Marg(s.wearer, s.seg), m);  // duplicate
        if (step == 60) {
          const marg_sample_t old = Sample(s, s.seq - 6, now - 60000);  // out of order
          Hand(node, channels::Marg(s.wearer, s.seg), old);
        }
      }
    }
    if (step % 20 == 0 && step < 200) {  // bob's head antenna: 5 Hz fixes for 2 s, walking north
      root_fix_t f;
      f.utime = now;
      f.receive_utime = now;
      f.wearer = "bob";
      f.source = "test";
      f.fix_type = root_fix_t::FIX_RTK_FIXED;
      f.latitude_deg = f.longitude_deg = f.height_m = NAN;
      const double t = step * 0.01;
      // Antenna = root + head's inboard end (pelvis + chest up) + lever 0.1 m up; upright reference.
      const double up = 1.75 * (0.072 + 0.216) + 0.1;
      const double antenna[3] = {100 + 1.0 * t, 50, -1.0 - up};
      for (int k = 0; k < 3; ++k) {
        f.p_local[k] = antenna[k];
        f.sigma_local[k] = 0.02;
        f.v_local[k] = NAN;
        f.lever_arm[k] = k == 2 ? -0.1 : 0.0;
      }
      f.age_s = 0;
      f.dgps_age_s = 1;
      f.dgps_station = 1;
      f.num_satellites = 12;
      f.hdop = 0.8f;
      f.antenna_segment = static_cast<int8_t>(Segment::kHead);
      Hand(node, channels::Fix("bob"), f);
    }
    if (step == 70) {
      const uint8_t junk[5] = {1, 2, 3, 4, 5};
      node.Deliver(channels::Marg("alice", Segment::kRightHand), junk, sizeof junk);  // undecodable
    }
    if (step == 120) {
      command_t c;
      c.utime = now;
      c.command_id = 42;
      c.wearer = "alice";
      c.command = command_t::CMD_CAPTURE_REFERENCE_POSE;
      c.argument = "";
      Hand(node, channels::Command(), c);
    }
    RunFor(node, clock, lcm, 10000);
    if (step == 150) bob_at_150 = sink.postures["bob"].back();
    if (!sink.postures["bob"].empty())
      thigh_states.emplace_back(step, sink.postures["bob"].back().segment_state[static_cast<int>(Segment::kLeftThigh)]);
  }
  const body_posture_t last = sink.postures["alice"].back();  // while all sensors were live
  const size_t alice_at_end = sink.postures["alice"].size();
  RunFor(node, clock, lcm, 1100000);  // one more health report (and every segment goes stale: no samples any more)
  // Both wearers were posed at 100 Hz while their sensors were live (3.0 s): one posture per
  // instant, numbered without a gap.
  for (const char* w : {"alice", "bob"}) {
    const auto& p = sink.postures[w];
    ASSERT_GE(p.size(), 299u) << w;
    const double span = 1e-6 * static_cast<double>(p.back().publish_utime - p.front().publish_utime);
    EXPECT_NEAR((p.size() - 1) / span, 100.0, 1.0) << w;
    for (size_t i = 1; i < p.size(); ++i) ASSERT_EQ(p[i].seq, p[i - 1].seq + 1);
  }
  // Once every sensor of a wearer is stale no posture is published (its health says stale): the
  // tick holds the pose for stale_timeout (0.25 s) after the last sample, then stops.
  EXPECT_LE(sink.postures["alice"].size(), alice_at_end + 26);
  EXPECT_LE(sink.postures["alice"].back().publish_utime, last.publish_utime + 260000);
  // The stalled sensor was flagged stale while silent and tracked again after it came back.
  bool stale = false, back = false;
  for (const auto& [step, st] : thigh_states) {
    if (step > 185 && step < 200) stale |= st == body_posture_t::SEGMENT_STALE;
    if (step > 230) back = st != body_posture_t::SEGMENT_STALE;
  }
  EXPECT_TRUE(stale);
  EXPECT_TRUE(back);
  // Counters match the faults.
  ASSERT_FALSE(sink.health["alice"].empty());
  const wearer_health_t& ha = sink.health["alice"].back();
  EXPECT_EQ(ha.samples_duplicate, 1);
  EXPECT_EQ(ha.samples_out_of_order, 1);
  EXPECT_EQ(ha.samples_malformed, 1);
  EXPECT_EQ(ha.samples_lost, 0);
  EXPECT_EQ(ha.samples_received, 900);
  const wearer_health_t& hb = sink.health["bob"].back();
  EXPECT_EQ(hb.samples_lost, 3);  // the pelvis's sequence gap; the silent thigh is stale, not lost
  EXPECT_EQ(hb.samples_duplicate, 0);
  EXPECT_GT(hb.posture_rate_hz, 0);
  EXPECT_TRUE(std::isfinite(sink.health["alice"].front().latency_p50_ms));
  // The capture command was carried out and answered; alice's segments are now in the reference
  // pose (identity), whatever the sensor mounting.
  ASSERT_EQ(sink.acks.size(), 1u);
  EXPECT_TRUE(sink.acks[0].ok);
  EXPECT_EQ(sink.acks[0].command_id, 42);
  EXPECT_NE(sink.acks[0].message.find("3 segments"), std::string::npos) << sink.acks[0].message;
  for (Segment s : {Segment::kRightUpperArm, Segment::kRightForearm, Segment::kRightHand}) {
    const int i = static_cast<int>(s);
    const Quat q{last.q_ws[i][0], last.q_ws[i][1], last.q_ws[i][2], last.q_ws[i][3]};
    EXPECT_LT(Angle(q) * 180 / M_PI, 1.0) << SegmentName(s);
    EXPECT_EQ(last.segment_state[i], body_posture_t::SEGMENT_TRACKED) << SegmentName(s);
  }
  EXPECT_EQ(last.segment_state[static_cast<int>(Segment::kLeftFoot)], body_posture_t::SEGMENT_UNTRACKED);
  EXPECT_EQ(sink.health["alice"].back().segment_state[static_cast<int>(Segment::kRightHand)],
            body_posture_t::SEGMENT_STALE);
  // Root: alice has no position source; bob's root is his antenna minus the head offset and the
  // lever arm, smoothed, walking north at 1 m/s; after the fixes stop it is extrapolated.
  EXPECT_EQ(last.root_state, body_posture_t::ROOT_NONE);
  EXPECT_TRUE(std::isnan(last.p_w_root[0]));
  EXPECT_EQ(bob_at_150.root_state, body_posture_t::ROOT_FIX);
  EXPECT_NEAR(bob_at_150.p_w_root[0], 100 + 1.5, 0.1);
  EXPECT_NEAR(bob_at_150.p_w_root[1], 50, 0.05);
  EXPECT_NEAR(bob_at_150.p_w_root[2], -1.0, 0.05);
  EXPECT_NEAR(bob_at_150.p_w_inboard[0][0], bob_at_150.p_w_root[0], 1e-9);  // the body is placed there
  EXPECT_EQ(sink.health["bob"].back().root_state, body_posture_t::ROOT_EXTRAPOLATED);
}

// A sample of a sensor whose segment has orientation q_seg (W: magnetic north = x), turning at
// `gyro` (sensor frame).
marg_sample_t SampleInPose(const Sensor& s, int64_t seq, int64_t utime, Quat q_seg, Vec3 gyro = {0, 0, 0}) {
  marg_sample_t m = Sample(s, seq, utime);
  const Quat q = q_seg * s.mount;
  const Vec3 a = RotateInverse(q, {0, 0, -9.81}), b = RotateInverse(q, {20, 0, 45});
  for (int i = 0; i < 3; ++i) {
    m.gyro[i] = gyro[i];
    m.accel[i] = a[i];
    m.mag[i] = b[i];
  }
  return m;
}

double SegmentAngleDeg(const body_posture_t& p, Segment s, Quat ref) {
  const int i = static_cast<int>(s);
  const Quat q{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]};
  return Angle(Conj(ref) * q) * 180 / M_PI;
}

// A restarted fusiond keeps the captured alignment (and the biases and counters) from its state
// file: after the restart the wearer holds the forearm raised, and the posture shows it raised;
// capture_after does not capture again. Without the state file the restart captures the raised
// arm as the reference pose and the posture shows it down: the test can fail.
TEST(FusionNode, ARestartKeepsTheAlignmentFromTheStateFile) {
  char tmpl[] = "/tmp/mocap_state_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  std::vector<Sensor> sensors;
  for (Segment seg : {Segment::kRightUpperArm, Segment::kRightForearm, Segment::kRightHand})
    sensors.push_back({"alice", seg, Normalized(Quat{n(rng), n(rng), n(rng), n(rng)})});
  const Quat raised = FromEulerZYX({0, 80 * M_PI / 180, 0});
  auto run = [&](FusionConfig cfg, int64_t t0, int steps, bool forearm_raised, body_posture_t* last,
                 wearer_health_t* health, FusionNode::Totals* totals) {
    lcm::LCM lcm("memq://");
    TestClock clock;
    clock.t = t0;
    FusionNode node(cfg, &lcm, &clock);
    Sink sink;
    lcm.subscribe("MOCAP/[^/]+/POSTURE", &Sink::Posture, &sink);
    lcm.subscribe("MOCAP/[^/]+/HEALTH", &Sink::Health, &sink);
    for (int step = 0; step < steps; ++step) {
      for (auto& s : sensors) {
        const Quat q = forearm_raised && s.seg == Segment::kRightForearm ? raised : Quat{};
        Hand(node, channels::Marg(s.wearer, s.seg), SampleInPose(s, s.seq++, clock.Wall(), q));
      }
      RunFor(node, clock, lcm, 10000);
    }
    RunFor(node, clock, lcm, 1000000);  // a health report
    node.Finish();
    std::string why;
    if (!cfg.state_file.empty()) {
      EXPECT_TRUE(node.SaveState(&why)) << why;
    }
    *last = sink.postures["alice"].back();
    *health = sink.health["alice"].back();
    *totals = node.totals();
    return node.wearers_restored();
  };
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  cfg.capture_after = 1;
  cfg.state_file = dir + "/fusiond.state";
  body_posture_t p;
  wearer_health_t h;
  FusionNode::Totals t;
  EXPECT_EQ(run(cfg, 0, 300, false, &p, &h, &t), 0);  // standing: captured at 1 s
  EXPECT_LT(SegmentAngleDeg(p, Segment::kRightForearm, Quat{}), 1.0);
  EXPECT_EQ(h.samples_received, 900);
  const std::string saved = mocap::test::Slurp(cfg.state_file);
  EXPECT_NE(saved.find("wearer.alice.captured = true"), std::string::npos) << saved;
  EXPECT_NE(saved.find("wearer.alice.offset.r_forearm = "), std::string::npos) << saved;
  // Restarted 2 s later with the forearm raised.
  sensors[0].seq = sensors[1].seq = sensors[2].seq = 0;  // the sensor daemons restarted too
  EXPECT_EQ(run(cfg, 5000000, 300, true, &p, &h, &t), 1);
  EXPECT_LT(SegmentAngleDeg(p, Segment::kRightForearm, raised), 2.0);
  EXPECT_LT(SegmentAngleDeg(p, Segment::kRightUpperArm, Quat{}), 1.0);
  EXPECT_EQ(h.samples_received, 1800);  // the counters go on
  // The control: no state file, the same restart captures the raised arm as the reference.
  FusionConfig none = cfg;
  none.state_file = "";
  EXPECT_EQ(run(none, 20000000, 300, true, &p, &h, &t), 0);
  EXPECT_LT(SegmentAngleDeg(p, Segment::kRightForearm, Quat{}), 1.0);
  EXPECT_EQ(h.samples_received, 900);
  // A damaged or too old state file is reported and not restored.
  std::ofstream(cfg.state_file) << "format = mocap-fusiond-state-1\nsaved_utime = 1700000000000000\n"
                                   "wearer.alice.offset.r_forearm = 1 1 1 1\n";
  EXPECT_EQ(run(cfg, 40000000, 200, true, &p, &h, &t), 0);
  FusionConfig old = cfg;
  old.state_max_age = 10;
  EXPECT_EQ(run(old, 60000000, 200, true, &p, &h, &t), 0);  // the file saved just above, 17 s before
}

// A reference pose is never captured while the wearer moves: the command is refused and says which
// segment turns; capture_after waits until the wearer stands still.
TEST(FusionNode, NoCaptureWhileTheWearerMoves) {
  lcm::LCM lcm("memq://");
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  cfg.capture_after = 0.5;
  TestClock clock;
  FusionNode node(cfg, &lcm, &clock);
  Sink sink;
  lcm.subscribe("MOCAP/[^/]+/POSTURE", &Sink::Posture, &sink);
  lcm.subscribe("MOCAP/CMD_ACK", &Sink::Ack, &sink);
  std::vector<Sensor> sensors = {{"bob", Segment::kPelvis, Quat{}}, {"bob", Segment::kRightForearm, Quat{}}};
  const Quat pose = FromEulerZYX({0, 0, 30 * M_PI / 180});
  for (int step = 0; step < 400; ++step) {
    // The forearm turns about the vertical at 1.5 rad/s for 2 s, then the wearer stands still.
    const bool turning = step < 200;
    const Quat arm_q = FromEulerZYX({1.5 * 0.01 * std::min(step, 200), 0, 0}) * pose;
    for (auto& s : sensors) {
      const bool arm = s.seg == Segment::kRightForearm;
      const Vec3 w = arm && turning ? RotateInverse(arm_q, {0, 0, 1.5}) : Vec3{};
      Hand(node, channels::Marg(s.wearer, s.seg), SampleInPose(s, s.seq++, clock.Wall(), arm ? arm_q : Quat{}, w));
    }
    if (step == 150) {
      command_t c;
      c.utime = clock.Wall();
      c.command_id = 7;
      c.wearer = "bob";
      c.command = command_t::CMD_CAPTURE_REFERENCE_POSE;
      Hand(node, channels::Command(), c);
    }
    RunFor(node, clock, lcm, 10000);
    if (step == 190) {  // not captured yet: the forearm shows its pose relative to the sensor frame
      EXPECT_FALSE(sink.postures["bob"].empty());
    }
  }
  ASSERT_EQ(sink.acks.size(), 1u);
  EXPECT_FALSE(sink.acks[0].ok);
  EXPECT_NE(sink.acks[0].message.find("r_forearm turning at 86 deg/s"), std::string::npos) << sink.acks[0].message;
  EXPECT_EQ(node.captures_refused(), 2);  // the command and capture_after's wait
  // Captured once still (capture_after): the pose became the reference.
  EXPECT_LT(SegmentAngleDeg(sink.postures["bob"].back(), Segment::kRightForearm, Quat{}), 1.0);
}

// wearer.<name>.segments: a capture while one of them has no live sensor (a body computer still
// starting it) is refused, naming it, and would have left that segment unaligned; once it
// publishes the capture takes every segment. capture_after waits for it too.
TEST(FusionNode, NoCaptureWhileASensorOfTheWearerIsSilent) {
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();
  cfg.Set("wearer.bob.segments", "pelvis r_forearm", "test");
  const Quat arm_pose = FromEulerZYX({0, 0, 30 * M_PI / 180});  // the arm's sensor sits 30 deg rolled
  // 3 s of a standing wearer whose forearm sensor starts at 1.5 s; captures commanded at 1 s and
  // 2.5 s when `command`. Returns what the node published.
  auto run = [&](const FusionConfig& c, bool command, int64_t* refused) {
    lcm::LCM lcm("memq://");
    TestClock clock;
    FusionNode node(c, &lcm, &clock);
    Sink sink;
    lcm.subscribe("MOCAP/[^/]+/POSTURE", &Sink::Posture, &sink);
    lcm.subscribe("MOCAP/CMD_ACK", &Sink::Ack, &sink);
    std::vector<Sensor> sensors = {{"bob", Segment::kPelvis, Quat{}}, {"bob", Segment::kRightForearm, Quat{}}};
    for (int step = 0; step < 300; ++step) {
      for (auto& s : sensors) {
        const bool arm = s.seg == Segment::kRightForearm;
        if (arm && step < 150) continue;  // the forearm's sensor starts late
        Hand(node, channels::Marg(s.wearer, s.seg), SampleInPose(s, s.seq++, clock.Wall(), arm ? arm_pose : Quat{}));
      }
      if (command && (step == 100 || step == 250)) {
        command_t cmd;
        cmd.utime = clock.Wall();
        cmd.command_id = step;
        cmd.wearer = "bob";
        cmd.command = command_t::CMD_CAPTURE_REFERENCE_POSE;
        Hand(node, channels::Command(), cmd);
      }
      RunFor(node, clock, lcm, 10000);
    }
    *refused = node.captures_refused();
    return sink;
  };
  int64_t refused = 0;
  const Sink sink = run(cfg, true, &refused);
  ASSERT_EQ(sink.acks.size(), 2u);
  EXPECT_FALSE(sink.acks[0].ok);
  EXPECT_NE(sink.acks[0].message.find("no live sensor on r_forearm (wearer.bob.segments)"), std::string::npos)
      << sink.acks[0].message;
  EXPECT_TRUE(sink.acks[1].ok) << sink.acks[1].message;
  EXPECT_NE(sink.acks[1].message.find("captured for 2 segments"), std::string::npos) << sink.acks[1].message;
  EXPECT_EQ(refused, 1);
  // Captured with the arm's sensor live: its 30 deg mounting became the reference.
  EXPECT_LT(SegmentAngleDeg(sink.postures.at("bob").back(), Segment::kRightForearm, Quat{}), 1.0);

  // capture_after (0.5 s after the first sample) waits for the forearm's sensor as well.
  FusionConfig auto_cfg = cfg;
  auto_cfg.capture_after = 0.5;
  const Sink auto_sink = run(auto_cfg, false, &refused);
  EXPECT_LT(SegmentAngleDeg(auto_sink.postures.at("bob").back(), Segment::kRightForearm, Quat{}), 1.0);
  // The key: segment names or all; anything else names the key.
  FusionConfig bad;
  EXPECT_THROW(bad.Set("wearer.bob.segments", "pelvis l_knee", "f:1"), std::invalid_argument);
  EXPECT_THROW(bad.Set("wearer.bob.segments", "", "f:1"), std::invalid_argument);
  bad.Set("wearer.bob.segments", "all", "f:1");
  EXPECT_EQ(bad.wearer_segments["bob"].size(), 15u);
  EXPECT_NE(bad.Dump().find("wearer.bob.segments = pelvis chest head"), std::string::npos) << bad.Dump();
}

// publish_orientations: with every posture, each live segment's filter output on
// MOCAP/<w>/<seg>/ORIENT, stamped with its own newest sample.
TEST(FusionNode, PublishesEachSegmentsOrientationWhenAsked) {
  lcm::LCM lcm("memq://");
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  cfg.publish_orientations = true;
  TestClock clock;
  FusionNode node(cfg, &lcm, &clock);
  struct Orients {
    std::vector<segment_orientation_t> got;
    void On(const lcm::ReceiveBuffer*, const std::string& ch, const segment_orientation_t* o) {
      EXPECT_EQ(ch, channels::Orientation(o->wearer, static_cast<Segment>(o->segment)));
      got.push_back(*o);
    }
  } rx;
  lcm.subscribe("MOCAP/[^/]+/[^/]+/ORIENT", &Orients::On, &rx);
  std::vector<Sensor> sensors = {{"alice", Segment::kPelvis, Quat{}}, {"alice", Segment::kHead, Quat{}}};
  int64_t last_utime = 0;
  for (int step = 0; step < 100; ++step) {
    last_utime = clock.Wall();
    for (auto& s : sensors) Hand(node, channels::Marg(s.wearer, s.seg), SampleInPose(s, s.seq++, last_utime, Quat{}));
    RunFor(node, clock, lcm, 10000);
  }
  std::map<int, int> per_segment;
  for (const auto& o : rx.got) {
    ++per_segment[o.segment];
    EXPECT_EQ(o.sensor_id, "alice-" + std::string(SegmentName(static_cast<Segment>(o.segment))));
    EXPECT_NEAR(std::hypot(std::hypot(o.q_ws[0], o.q_ws[1]), std::hypot(o.q_ws[2], o.q_ws[3])), 1.0, 1e-9);
    EXPECT_LE(o.utime, last_utime);
  }
  EXPECT_EQ(per_segment.size(), 2u);
  EXPECT_GE(per_segment[static_cast<int>(Segment::kPelvis)], 95);
  EXPECT_GE(rx.got.back().utime, last_utime - 20000);  // the newest sample a posture had
  // Off by default: nothing on ORIENT.
  FusionConfig off;
  lcm::LCM lcm2("memq://");
  FusionNode quiet(off, &lcm2, &clock);
  Orients none;
  lcm2.subscribe("MOCAP/[^/]+/[^/]+/ORIENT", &Orients::On, &none);
  for (int step = 0; step < 20; ++step) {
    for (auto& s : sensors) Hand(quiet, channels::Marg(s.wearer, s.seg), SampleInPose(s, s.seq++, clock.Wall(), Quat{}));
    RunFor(quiet, clock, lcm2, 10000);
  }
  EXPECT_TRUE(none.got.empty());
}

}  // namespace
}  // namespace mocap::fusion

namespace mocap::fusion {
namespace {

// Three sensors on one rigid body that stands 1 s (the reference pose captured at 0.5 s), then turns
// about the vertical at 90 deg/s, sampled at 100 Hz either together (one instant, delivered pelvis
// first) or at staggered phases. Every posture must be of
// one instant: the segments agree with each other (a posture mixing two instants would put them
// 0.9 deg apart), no segment is late, and the postures come at the sensors' rate.
std::vector<body_posture_t> TurningBody(const std::vector<int64_t>& phases_us, int64_t stall_from_us = -1,
                                        int64_t stall_us = 0, int64_t jitter_us = 0,
                                        const std::string& instant = "complete") {
  lcm::LCM lcm("memq://");
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  cfg.capture_after = 0.5;
  cfg.posture_instant = instant;
  TestClock clock;
  FusionNode node(cfg, &lcm, &clock);
  Sink sink;
  lcm.subscribe("MOCAP/[^/]+/POSTURE", &Sink::Posture, &sink);
  const std::vector<Segment> segs = {Segment::kPelvis, Segment::kLeftThigh, Segment::kLeftShank};
  const double w = M_PI / 2;  // rad/s
  const Vec3 field{20, 1, 45};
  const int64_t t0 = clock.Wall();
  std::vector<int64_t> seq(segs.size(), 0);
  std::multimap<int64_t, std::pair<std::string, marg_sample_t>> in_flight;  // delivery time -> message
  for (int64_t t = 0; t < 4000000; t += 1000) {  // 1 ms steps
    for (size_t k = 0; k < segs.size(); ++k) {
      if ((t - phases_us[k]) % 10000 != 0 || t < phases_us[k]) continue;
      if (k == 2 && stall_from_us >= 0 && t >= stall_from_us && t < stall_from_us + stall_us) {
        ++seq[k];  // lost on the way
        continue;
      }
      auto angle = [&](int64_t x) { return x < 1000000 ? 0.0 : w * 1e-6 * static_cast<double>(x - 1000000); };
      const Quat q = FromAxisAngle({0, 0, 1}, angle(t));
      const double rate = (angle(t) - angle(t - 10000)) / 0.01;  // the interval's mean rate: exact
      marg_sample_t m;
      m.utime = t0 + t;
      m.seq = seq[k]++;
      m.sensor_id = "s" + std::to_string(k);
      m.wearer = "ann";
      m.segment = static_cast<int8_t>(segs[k]);
      const Vec3 a = RotateInverse(q, {0, 0, -9.81}), b = RotateInverse(q, field);
      for (int i = 0; i < 3; ++i) {
        m.gyro[i] = i == 2 ? rate : 0;
        m.accel[i] = a[i];
        m.mag[i] = b[i];
      }
      m.temperature = 25;
      m.flags = 0;
      // Delivery: the pelvis at once, the others jitter_us late every other cycle (a radio link).
      const int64_t delay = k > 0 && (t / 10000) % 2 == 0 ? jitter_us : 0;
      in_flight.emplace(t + delay, std::make_pair(channels::Marg("ann", segs[k]), m));
    }
    while (!in_flight.empty() && in_flight.begin()->first <= t) {
      Hand(node, in_flight.begin()->second.first, in_flight.begin()->second.second);
      in_flight.erase(in_flight.begin());
    }
    RunFor(node, clock, lcm, 1000);
  }
  return sink.postures["ann"];
}

double WorstSpreadDeg(const std::vector<body_posture_t>& ps, int64_t from_utime, int* late = nullptr) {
  double worst = 0;
  for (const auto& p : ps) {
    if (p.utime < from_utime) continue;
    auto q = [&](Segment s) {
      const int i = static_cast<int>(s);
      return Quat{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]};
    };
    worst = std::max({worst, AngleBetween(q(Segment::kPelvis), q(Segment::kLeftThigh)),
                      AngleBetween(q(Segment::kPelvis), q(Segment::kLeftShank))});
    if (late)
      for (int i : {0, 9, 10}) *late += p.segment_age_us[i] > 0;
  }
  return worst * 180 / M_PI;
}

TEST(FusionNode, EveryPostureIsOfOneInstant) {
  struct Case {
    std::vector<int64_t> phases;
    int64_t jitter;
  };
  for (const Case& c : std::vector<Case>{{{0, 0, 0}, 0}, {{0, 3000, 7000}, 0}, {{0, 0, 0}, 4000}}) {
    const auto& phases = c.phases;
    const auto ps = TurningBody(phases, -1, 0, c.jitter);
    ASSERT_GT(ps.size(), 350u);
    const int64_t from = ps.front().utime + 1500000;  // settled
    int late = 0;
    const double spread = WorstSpreadDeg(ps, from, &late);
    std::printf("phases %lld/%lld/%lld us, delivery jitter %lld us: %zu postures, segments at most %.4f deg apart, %d late\n",
                static_cast<long long>(phases[0]), static_cast<long long>(phases[1]), static_cast<long long>(phases[2]),
                static_cast<long long>(c.jitter), ps.size(), spread, late);
    EXPECT_LT(spread, 0.05);  // mixing two instants: 0.9 deg
    EXPECT_EQ(late, 0);
    EXPECT_NEAR(static_cast<double>(ps.size()), 400, 8);  // one per sensor cycle (100 Hz, 4 s)
    for (size_t i = 1; i < ps.size(); ++i) EXPECT_GT(ps[i].utime, ps[i - 1].utime);
  }
}

TEST(FusionNode, TheNewestInstantCarriesTheOthersForwardWithTheirGyros) {
  // posture_instant = newest: at the last sensor's sample, the others (3 and 7 ms older) carried
  // forward with their gyros: still one instant (a constant rate is carried exactly), flagged, and
  // published at once (latency 0 on this clock, against up to 7 ms for "complete").
  const auto ps = TurningBody({0, 3000, 7000}, -1, 0, 0, "newest");
  const auto pc = TurningBody({0, 3000, 7000}, -1, 0, 0, "complete");
  const int64_t from = ps.front().utime + 1500000;
  EXPECT_LT(WorstSpreadDeg(ps, from), 0.05);
  int flagged = 0;
  int64_t lat_newest = 0, lat_complete = 0;
  for (const auto& p : ps)
    if (p.utime >= from) {
      flagged += (p.flags & body_posture_t::FLAG_PREDICTED) != 0;
      lat_newest = std::max(lat_newest, p.publish_utime - p.utime);
    }
  for (const auto& p : pc)
    if (p.utime >= from) lat_complete = std::max(lat_complete, p.publish_utime - p.utime);
  std::printf("worst latency on the test clock: newest %lld us, complete %lld us\n", static_cast<long long>(lat_newest),
              static_cast<long long>(lat_complete));
  EXPECT_GT(flagged, 200);
  EXPECT_LT(lat_newest, lat_complete);
  EXPECT_GE(lat_complete, 6000);
}

TEST(FusionNode, AStalledSensorIsHeldAndMarkedLateNotMixedSilently) {
  // The shank's samples stop for 120 ms (< stale_timeout): the tick publishes the others at their
  // instant with the shank held, its segment_age_us saying how late it is.
  const auto ps = TurningBody({0, 0, 0}, 2000000, 120000);
  int late_postures = 0;
  int32_t worst_age = 0;
  for (const auto& p : ps) {
    const int shank = static_cast<int>(Segment::kLeftShank);
    if (p.segment_age_us[shank] > 0) {
      ++late_postures;
      worst_age = std::max(worst_age, p.segment_age_us[shank]);
      EXPECT_EQ(p.segment_age_us[0], 0);
      EXPECT_NE(p.segment_state[shank], body_posture_t::SEGMENT_STALE);  // late, not yet stale
    }
  }
  EXPECT_GT(late_postures, 3);
  EXPECT_GE(worst_age, 60000);
  EXPECT_LE(worst_age, 130000);
  // Outside the stall, one instant again.
  EXPECT_LT(WorstSpreadDeg(ps, ps.front().utime + 2300000), 0.05);
}

}  // namespace
}  // namespace mocap::fusion

namespace mocap::fusion {
namespace {

// Known mountings (wearer.<name>.mount.<segment>): sensors strapped on at random, the wearer never
// stands in the reference pose (no capture) and holds the shank bent 30 deg: the segments are right
// from the start, tracked, and a capture in that bent pose leaves them alone.
TEST(FusionNode, KnownMountingsNeedNoCapture) {
  lcm::LCM lcm("memq://");
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  const Quat m_pelvis = Normalized(Quat{0.3, -0.5, 0.7, 0.2}), m_shank = Normalized(Quat{0.8, 0.1, -0.4, 0.6});
  auto fmt = [](const Quat& q) {
    char b[128];
    std::snprintf(b, sizeof b, "%.17g %.17g %.17g %.17g", q.w, q.x, q.y, q.z);
    return std::string(b);
  };
  cfg.Set("wearer.ann.mount.pelvis", fmt(m_pelvis), "test");
  cfg.Set("wearer.ann.mount.l_shank", fmt(m_shank), "test");
  cfg.capture_after = 2;  // a capture in the bent pose, half-way (turning at 11 deg/s: allowed)
  TestClock clock;
  FusionNode node(cfg, &lcm, &clock);
  Sink sink;
  lcm.subscribe("MOCAP/[^/]+/POSTURE", &Sink::Posture, &sink);
  const Vec3 field{20, 0, 45};  // magnetic north = true north
  const double w = 0.2;         // rad/s about the vertical
  auto truth = [&](Segment s, double t) {
    const Quat turn = FromAxisAngle({0, 0, 1}, w * t);
    return s == Segment::kPelvis ? turn : turn * FromAxisAngle({0, 1, 0}, -30 * M_PI / 180);
  };
  const int64_t t0 = clock.Wall();
  int64_t seq = 0;
  for (int k = 0; k < 400; ++k) {
    const double t = 0.01 * k;
    for (Segment s : {Segment::kPelvis, Segment::kLeftShank}) {
      const Quat q_sensor = truth(s, t) * (s == Segment::kPelvis ? m_pelvis : m_shank);
      marg_sample_t m;
      m.utime = t0 + 10000 * k;
      m.seq = seq;
      m.sensor_id = std::string("s") + std::string(SegmentName(s));
      m.wearer = "ann";
      m.segment = static_cast<int8_t>(s);
      const Vec3 g = RotateInverse(q_sensor, {0, 0, w}), a = RotateInverse(q_sensor, {0, 0, -9.81}),
                 b = RotateInverse(q_sensor, field);
      for (int i = 0; i < 3; ++i) {
        m.gyro[i] = g[i];
        m.accel[i] = a[i];
        m.mag[i] = b[i];
      }
      m.temperature = 25;
      m.flags = 0;
      Hand(node, channels::Marg("ann", s), m);
    }
    ++seq;
    RunFor(node, clock, lcm, 10000);
  }
  const auto& ps = sink.postures["ann"];
  ASSERT_GT(ps.size(), 300u);
  double worst = 0;
  int tracked = 0;
  for (const auto& p : ps) {
    const double t = 1e-6 * static_cast<double>(p.utime - t0);
    if (t < 1.5) continue;
    for (Segment s : {Segment::kPelvis, Segment::kLeftShank}) {
      const int i = static_cast<int>(s);
      tracked += p.segment_state[i] == body_posture_t::SEGMENT_TRACKED;
      worst = std::max(worst, AngleBetween(Quat{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]}, truth(s, t)));
    }
  }
  std::printf("known mountings, no capture: worst segment error %.3f deg, %d tracked segment postures\n",
              worst * 180 / M_PI, tracked);
  EXPECT_LT(worst * 180 / M_PI, 1.0);  // the capture took the bent shank as the reference: 30 deg
  EXPECT_GT(tracked, 400);
  // A bad mounting is a configuration error naming the key.
  FusionConfig bad;
  EXPECT_THROW(bad.Set("wearer.ann.mount.l_shank", "1 0 0", "f:1"), std::invalid_argument);
  EXPECT_THROW(bad.Set("wearer.ann.mount.l_shank", "0 0 0 0", "f:1"), std::invalid_argument);
  EXPECT_THROW(bad.Set("wearer.ann.mount.l_knee", "1 0 0 0", "f:1"), std::invalid_argument);
  // The wearer's sex picks the anthropometric table; a bad value names its key.
  FusionConfig sexed;
  sexed.Set("wearer.ann.height", "1.70", "f:1");
  sexed.Set("wearer.ann.sex", "female", "f:2");
  sexed.Set("wearer.ann.mass", "61", "f:3");
  sexed.Set("wearer.bob.height", "1.70", "f:4");
  sexed.Set("wearer.bob.sex", "male", "f:5");
  const auto ann = sexed.DimensionsOf("ann"), bob = sexed.DimensionsOf("bob");
  EXPECT_EQ(ann.sex, body::Sex::kFemale);
  EXPECT_EQ(ann.mass_kg, 61);
  EXPECT_LT(ann.length[static_cast<int>(Segment::kLeftThigh)], bob.length[static_cast<int>(Segment::kLeftThigh)] - 0.04);
  EXPECT_NE(sexed.Dump().find("wearer.ann.sex = female"), std::string::npos);
  try {
    sexed.Set("wearer.cat.sex", "f", "f:6");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("wearer.cat.sex"), std::string::npos) << e.what();
  }
  sexed.Set("wearer.cat.mass", "1000", "f:7");
  EXPECT_THROW(sexed.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace mocap::fusion
