// The fusion node under hostile input (issue: bounded receivers, counters that stay true): wild
// sequence numbers and times, a restarted sensor, a clock step, a flood of phantom wearers, a fix
// on another wearer's channel, a command flood, non-finite samples. Virtual clock, Deliver: exact.
#include <gtest/gtest.h>

#include <climits>
#include <cmath>
#include <map>

#include "fusion_node.h"
#include "fusion/node_test_support.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/node_status_t.hpp"
#include "mocap/root_fix_t.hpp"
#include "mocap/wearer_health_t.hpp"

namespace mocap::fusion {
namespace {

using test::Hand;
using test::TestClock;

// Collects the node's output through its sink (what it would publish).
struct Out {
  std::map<std::string, int> postures;  // by wearer
  std::map<std::string, body_posture_t> last_posture;
  std::map<std::string, wearer_health_t> health;
  std::vector<command_ack_t> acks;
  std::map<std::string, int64_t> node;  // the last node_status_t's counters
  int messages = 0;
  void operator()(const std::string& ch, const void* data, int size) {
    ++messages;
    if (ch.size() > 8 && ch.compare(ch.size() - 8, 8, "/POSTURE") == 0) {
      body_posture_t p;
      ASSERT_GT(p.decode(data, 0, size), 0);
      ++postures[p.wearer];
      last_posture[p.wearer] = p;
    } else if (ch == "MOCAP/CMD_ACK") {
      command_ack_t a;
      ASSERT_GT(a.decode(data, 0, size), 0);
      acks.push_back(a);
    } else if (ch == "MOCAP/NODE/fusiond") {
      node_status_t n;
      ASSERT_GT(n.decode(data, 0, size), 0);
      for (int i = 0; i < n.num_counters; ++i) node[n.counter_names[i]] = n.counter_values[i];
    } else if (ch.size() > 7 && ch.compare(ch.size() - 7, 7, "/HEALTH") == 0 && ch.find("/", 6) == ch.rfind("/")) {
      wearer_health_t h;
      ASSERT_GT(h.decode(data, 0, size), 0);
      health[h.wearer] = h;
    }
  }
};

marg_sample_t Sample(const std::string& wearer, Segment s, int64_t seq, int64_t utime) {
  marg_sample_t m;
  m.utime = utime;
  m.seq = seq;
  m.sensor_id = wearer + "-" + std::string(SegmentName(s));
  m.wearer = wearer;
  m.segment = static_cast<int8_t>(s);
  const double a[3] = {0, 0, -9.81}, b[3] = {20, 1, 45};
  for (int i = 0; i < 3; ++i) {
    m.gyro[i] = 0;
    m.accel[i] = a[i];
    m.mag[i] = b[i];
  }
  m.temperature = 25;
  m.flags = 0;
  return m;
}

FusionConfig ZeroPose() {
  FusionConfig c;
  c.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  return c;
}

struct Rig {
  TestClock clock;
  Out out;
  std::unique_ptr<lcm::LCM> lcm = std::make_unique<lcm::LCM>("memq://");
  std::unique_ptr<FusionNode> node;
  explicit Rig(FusionConfig cfg = ZeroPose()) {
    node = std::make_unique<FusionNode>(cfg, lcm.get(), &clock);
    node->SetSink([this](const std::string& ch, const void* d, int n) { out(ch, d, n); });
  }
  // The wearer's three sensors, one sample each at the current time.
  void Tick(const std::string& wearer, int64_t seq, int64_t utime_offset = 0) {
    for (Segment s : {Segment::kPelvis, Segment::kLeftThigh, Segment::kRightThigh})
      Hand(*node, channels::Marg(wearer, s), Sample(wearer, s, seq, clock.Wall() + utime_offset));
  }
  void Advance(int64_t us) {
    for (int64_t end = clock.t + us; clock.t < end;) {
      clock.t = std::min(end, clock.t + 1000);
      node->Advance();
    }
  }
};

// A sample beyond any worn sensor's range (a corrupt sender) is malformed: counted, not fused, not
// lost; the postures stay finite.
TEST(FusionNodeHostile, OutOfRangeSamplesAreMalformedAndNeverFused) {
  Rig rig;
  const std::string ch = channels::Marg("ann", Segment::kPelvis);
  for (int k = 0; k < 200; ++k) {
    if (k == 50 || k == 60) {
      marg_sample_t m = Sample("ann", Segment::kPelvis, k, rig.clock.Wall());
      if (k == 50) m.gyro[1] = 1e200;
      else m.accel[0] = 1e6;
      Hand(*rig.node, ch, m);
      for (Segment s : {Segment::kLeftThigh, Segment::kRightThigh})
        Hand(*rig.node, channels::Marg("ann", s), Sample("ann", s, k, rig.clock.Wall()));
    } else {
      rig.Tick("ann", k);
    }
    rig.Advance(10000);
  }
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.malformed, 2);
  EXPECT_EQ(t.received, 598);  // accepted samples
  EXPECT_EQ(t.lost, 0);
  const auto& p = rig.out.last_posture["ann"];
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(std::isfinite(p.q_ws[static_cast<int>(Segment::kPelvis)][k]));
}

TEST(FusionNodeHostile, OneWildSequenceNumberOrTimeNeitherBlindsASegmentNorInflatesLost) {
  Rig rig;
  const std::string ch = channels::Marg("ann", Segment::kPelvis);
  for (int k = 0; k < 300; ++k) {
    rig.Tick("ann", k);
    if (k == 100) Hand(*rig.node, ch, Sample("ann", Segment::kPelvis, int64_t{9000000000000000000}, rig.clock.Wall()));
    if (k == 150) Hand(*rig.node, ch, Sample("ann", Segment::kPelvis, k + 1, int64_t{9000000000000000000}));
    if (k == 160) Hand(*rig.node, ch, Sample("ann", Segment::kPelvis, k + 1, INT64_MIN));
    if (k == 170) Hand(*rig.node, ch, Sample("ann", Segment::kPelvis, -5, rig.clock.Wall()));
    rig.Advance(10000);
  }
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.lost, 0);
  EXPECT_EQ(t.received, 900);
  EXPECT_EQ(t.out_of_order, 1);  // the seq 9e18
  EXPECT_EQ(t.malformed, 3);     // a time past 2255 (9e18), one before 1970 (INT64_MIN), a negative seq
  EXPECT_EQ(t.seq_resyncs, 0);
  EXPECT_EQ(t.clock_resyncs, 0);
  // 100 Hz throughout, and the pelvis tracked at the end.
  EXPECT_GE(rig.out.postures["ann"], 298);
  EXPECT_NE(rig.out.last_posture["ann"].segment_state[static_cast<int>(Segment::kPelvis)],
            body_posture_t::SEGMENT_STALE);
}

TEST(FusionNodeHostile, ARestartedSensorIsAcceptedAtOnceAndItsGapCountedAsLost) {
  Rig rig;
  for (int k = 0; k < 500; ++k) {
    rig.Tick("ann", k);
    rig.Advance(10000);
  }
  rig.Advance(1000000);  // the daemons are down for 1 s (100 samples each), then count from 0 again
  int postures_before = rig.out.postures["ann"];
  for (int k = 0; k < 100; ++k) {
    rig.Tick("ann", k);
    rig.Advance(10000);
  }
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.sensor_restarts, 3);
  EXPECT_EQ(t.out_of_order, 0);
  EXPECT_EQ(t.received, 1800);
  EXPECT_NEAR(static_cast<double>(t.lost), 3 * 100, 3 * 2);  // the second without samples
  EXPECT_GE(rig.out.postures["ann"] - postures_before, 99);   // posed again from the first sample
}

TEST(FusionNodeHostile, AStepOfTheSensorsClockResyncsAfterThreeSamples) {
  Rig rig;
  for (int k = 0; k < 100; ++k) {
    rig.Tick("ann", k);
    rig.Advance(10000);
  }
  // The sensor host's clock is set back an hour and its counter jumps: three samples, then the new base.
  for (int k = 0; k < 100; ++k) {
    rig.Tick("ann", 1000000 + k, -3600000000LL);
    rig.Advance(10000);
  }
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.seq_resyncs, 3);
  EXPECT_EQ(t.out_of_order, 3 * 2);
  EXPECT_EQ(t.received, 3 * 198);
  EXPECT_EQ(t.lost, 0);
  EXPECT_NE(rig.out.last_posture["ann"].segment_state[static_cast<int>(Segment::kPelvis)],
            body_posture_t::SEGMENT_STALE);
  EXPECT_GE(rig.out.postures["ann"], 195);
}

TEST(FusionNodeHostile, AfterAResetCommandTheNextSamplesAreTakenAtOnce) {
  Rig rig;
  for (int k = 0; k < 50; ++k) {
    rig.Tick("ann", k);
    rig.Advance(10000);
  }
  command_t c;
  c.utime = rig.clock.Wall();
  c.command_id = 1;
  c.wearer = "ann";
  c.command = command_t::CMD_RESET_FILTERS;
  c.argument = "";
  Hand(*rig.node, channels::Command(), c);
  for (int k = 50; k < 100; ++k) {
    rig.Tick("ann", k);
    rig.Advance(10000);
  }
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.received, 300);
  EXPECT_EQ(t.out_of_order, 0);
  EXPECT_EQ(t.seq_resyncs, 0);
}

TEST(FusionNodeHostile, NonFiniteSampleIsMalformedNotLost) {
  Rig rig;
  for (int k = 0; k < 100; ++k) {
    marg_sample_t m = Sample("ann", Segment::kPelvis, k, rig.clock.Wall());
    if (k == 50) m.gyro[1] = NAN;
    if (k == 60) m.accel[0] = INFINITY;
    Hand(*rig.node, channels::Marg("ann", Segment::kPelvis), m);
    rig.Advance(10000);
  }
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.malformed, 2);
  EXPECT_EQ(t.lost, 0);
  EXPECT_EQ(t.received, 98);
}

TEST(FusionNodeHostile, PhantomWearersAreCappedExpireAndAreNotAmplified) {
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  cfg.max_wearers = 50;
  cfg.wearer_timeout = 5;
  Rig rig(cfg);
  int sent = 0;
  for (int k = 0; k < 1000; ++k) {  // 10 s: ann, and 100 phantoms a tick for the first second
    rig.Tick("ann", k);
    if (k < 100)
      for (int j = 0; j < 100; ++j, ++sent)
        Hand(*rig.node, channels::Marg("p" + std::to_string(k * 100 + j), Segment::kHead),
             Sample("p" + std::to_string(k * 100 + j), Segment::kHead, 0, rig.clock.Wall()));
    rig.Advance(10000);
  }
  const FusionNode::Totals t = rig.node->totals();
  // ann kept 100 Hz; no more than 49 phantoms were ever tracked, each posed once per sample it sent.
  EXPECT_GE(rig.out.postures["ann"], 998);
  int phantom_postures = 0;
  for (const auto& [w, n] : rig.out.postures)
    if (w != "ann") phantom_postures += n;
  EXPECT_LE(phantom_postures, sent);
  EXPECT_GT(t.wearers_refused, 9000);
  EXPECT_EQ(t.wearers_refused + t.wearers_expired + (t.wearers - 1), sent);
  // Five seconds after the flood every phantom is gone.
  EXPECT_EQ(t.wearers, 1);
  EXPECT_EQ(rig.out.node["wearers"], 1);
  EXPECT_EQ(rig.out.node["wearers_refused"], t.wearers_refused);
  // ann's sensors stop too: once stale (0.25 s), only health is sent.
  rig.Advance(300000);
  const int before = rig.out.messages;
  rig.Advance(2000000);
  EXPECT_LE(rig.out.messages - before, 2 * 2);  // ann's and the node's health, twice
}

TEST(FusionNodeHostile, PayloadsThatContradictTheirChannelAreMalformed) {
  Rig rig;
  for (int k = 0; k < 50; ++k) {
    rig.Tick("ann", k);
    rig.Advance(10000);
  }
  // A MARG sample for ann on mallory's channel and on another segment's: malformed, no wearer made.
  Hand(*rig.node, channels::Marg("mallory", Segment::kPelvis), Sample("ann", Segment::kPelvis, 50, rig.clock.Wall()));
  Hand(*rig.node, channels::Marg("ann", Segment::kHead), Sample("ann", Segment::kPelvis, 50, rig.clock.Wall()));
  // A fix naming ann on mallory's channel moves nobody.
  root_fix_t f;
  f.utime = f.receive_utime = rig.clock.Wall();
  f.wearer = "ann";
  f.source = "x";
  f.fix_type = root_fix_t::FIX_RTK_FIXED;
  f.latitude_deg = f.longitude_deg = f.height_m = 0;
  for (int k = 0; k < 3; ++k) {
    f.p_local[k] = 1000;
    f.sigma_local[k] = 0.01;
    f.v_local[k] = 0;
    f.lever_arm[k] = 0;
  }
  f.antenna_segment = static_cast<int8_t>(Segment::kPelvis);
  Hand(*rig.node, channels::Fix("mallory"), f);
  rig.Tick("ann", 50);
  rig.Advance(1000000);
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.fixes_mismatched, 1);
  EXPECT_EQ(t.fixes, 0);
  EXPECT_EQ(t.wearers, 1);
  EXPECT_EQ(t.malformed, 2);
  EXPECT_EQ(rig.out.last_posture["ann"].root_state, body_posture_t::ROOT_NONE);
}

TEST(FusionNodeHostile, CommandsAreRateLimitedAndOnlyLiveWearersAnswer) {
  FusionConfig cfg;
  cfg.capture_posture = body::StandingPosture::Zero();  // the synthetic sensors stand in the zero pose
  cfg.max_commands_per_s = 10;
  Rig rig(cfg);
  for (int k = 0; k < 100; ++k) {
    rig.Tick("ann", k);
    if (k == 0)  // bob: one sample, then silent
      Hand(*rig.node, channels::Marg("bob", Segment::kHead), Sample("bob", Segment::kHead, 0, rig.clock.Wall()));
    rig.Advance(10000);
  }
  command_t c;
  c.utime = rig.clock.Wall();
  c.wearer = "";
  c.command = command_t::CMD_ALIGN_HEADING;
  c.argument = "";
  for (int i = 0; i < 1000; ++i) {  // a burst of 1000 commands for every wearer
    c.command_id = i;
    Hand(*rig.node, channels::Command(), c);
  }
  const FusionNode::Totals t = rig.node->totals();
  EXPECT_EQ(t.commands, 20);  // the two-second burst allowance
  EXPECT_EQ(t.commands_rate_limited, 980);
  ASSERT_EQ(rig.out.acks.size(), 20u);  // ann only: bob has no live sensor
  for (const auto& a : rig.out.acks) EXPECT_EQ(a.wearer, "ann");
  rig.Advance(1000000);  // tokens come back at 10 per second
  c.command_id = 5000;
  for (int i = 0; i < 20; ++i) Hand(*rig.node, channels::Command(), c);
  EXPECT_EQ(rig.node->totals().commands, 30);
}

}  // namespace
}  // namespace mocap::fusion
