// UWB tag lines (DWM1001 lec/lep) and the anchor-to-site transform; the fix simulator's statistics.
#include <gtest/gtest.h>

#include <cmath>

#include "mocap/positioning/fix_simulator.h"
#include "mocap/positioning/uwb.h"

namespace mocap::positioning {
namespace {

TEST(Uwb, LecLineWithRangesAndPosition) {
  UwbPosition u;
  ASSERT_EQ(ParseUwbLine("DIST,3,AN0,1151,5.00,8.00,2.25,6.48,AN1,0CA8,0.00,0.00,2.25,4.54,AN2,111C,5.00,0.00,2.25,3.08,"
                         "POS,2.55,2.01,1.56,97\r",
                         &u),
            UwbResult::kPosition);
  EXPECT_DOUBLE_EQ(u.p_A.x, 2.55);
  EXPECT_DOUBLE_EQ(u.p_A.y, 2.01);
  EXPECT_DOUBLE_EQ(u.p_A.z, 1.56);
  EXPECT_EQ(u.quality, 97);
  EXPECT_EQ(u.anchors, 3);
}

TEST(Uwb, LepLineAndRangesOnly) {
  UwbPosition u;
  ASSERT_EQ(ParseUwbLine("POS,-1.25,10.5,0.80,64", &u), UwbResult::kPosition);
  EXPECT_DOUBLE_EQ(u.p_A.x, -1.25);
  EXPECT_EQ(u.quality, 64);
  EXPECT_EQ(u.anchors, -1);
  EXPECT_EQ(ParseUwbLine("DIST,2,AN0,1151,5.00,8.00,2.25,6.48,AN1,0CA8,0.00,0.00,2.25,4.54", &u), UwbResult::kRangesOnly);
  EXPECT_EQ(ParseUwbLine("DIST,0", &u), UwbResult::kRangesOnly);
}

TEST(Uwb, BrokenLinesAreMalformedAndPromptsIgnored) {
  UwbPosition u;
  EXPECT_EQ(ParseUwbLine("", &u), UwbResult::kIgnored);
  EXPECT_EQ(ParseUwbLine("dwm> lec", &u), UwbResult::kIgnored);
  EXPECT_EQ(ParseUwbLine("POS,1.0,2.0,3.0", &u), UwbResult::kMalformed);          // no quality
  EXPECT_EQ(ParseUwbLine("POS,1.0,,3.0,50", &u), UwbResult::kMalformed);          // empty field
  EXPECT_EQ(ParseUwbLine("POS,1.0,2.0,3.0,150", &u), UwbResult::kMalformed);      // quality > 100
  EXPECT_EQ(ParseUwbLine("POS,1.0,2.0,nan,50", &u), UwbResult::kMalformed);       // not finite
  EXPECT_EQ(ParseUwbLine("POS,1.0,2x,3.0,50", &u), UwbResult::kMalformed);
  EXPECT_EQ(ParseUwbLine("DIST,3,AN0,1151,5.00,8.00,2.25,6.48,AN1,0CA8", &u), UwbResult::kMalformed);  // truncated
  EXPECT_EQ(ParseUwbLine("DIST,1,XX0,1151,5.00,8.00,2.25,6.48,POS,1,2,3,50", &u), UwbResult::kMalformed);
  EXPECT_EQ(ParseUwbLine("DIST,1,AN0,1151,5.00,8.00,2.25,6.48,POS,1,2,3", &u), UwbResult::kMalformed);
}

TEST(Uwb, AnchorTransformHeadingAndRoundTrip) {
  AnchorTransform t;
  t.heading_deg = 90;  // anchor x points east, so anchor y points north
  t.origin_W = {100, -50, 2};
  const Vec3 w = t.ToSite({1, 2, 3});
  EXPECT_NEAR(w.x, 100 + 2, 1e-12);  // north = y_A
  EXPECT_NEAR(w.y, -50 + 1, 1e-12);  // east = x_A
  EXPECT_NEAR(w.z, 2 - 3, 1e-12);    // down = -z_A
  t.heading_deg = 0;                 // x north, y west
  const Vec3 w0 = t.ToSite({1, 2, 3});
  EXPECT_NEAR(w0.x, 101, 1e-12);
  EXPECT_NEAR(w0.y, -52, 1e-12);
  for (double h : {0.0, 33.0, 181.0, -75.0}) {
    t.heading_deg = h;
    const Vec3 p{3.5, -7.25, 1.5};
    const Vec3 back = t.FromSite(t.ToSite(p));
    EXPECT_NEAR(back.x, p.x, 1e-12);
    EXPECT_NEAR(back.y, p.y, 1e-12);
    EXPECT_NEAR(back.z, p.z, 1e-12);
    // A rotation: distances kept.
    const Vec3 a = t.ToSite({0, 0, 0}), b = t.ToSite(p);
    EXPECT_NEAR(std::hypot(b.x - a.x, b.y - a.y, b.z - a.z), std::hypot(p.x, p.y, p.z), 1e-12);
  }
}

// The simulated error matches its configuration (deterministic for the seed).
TEST(FixSimulator, ErrorStatisticsRateLatencyAndOutages) {
  for (const char* profile : {"dgps", "rtk"}) {
    FixSimulatorConfig c = FixSimulatorConfig::Preset(profile);
    c.outages.push_back({100, 110});
    FixSimulator s(c);
    double se = 0, last_t = -1;
    long n = 0, in_outage = 0;
    while (true) {
      const SimulatedFix f = s.Next();
      if (f.t_valid > 600) break;
      if (f.t_valid >= 100 && f.t_valid < 110) ++in_outage;
      EXPECT_NEAR(f.t_available - f.t_valid, c.latency_s, 1e-12);
      if (last_t >= 0 && !(f.t_valid >= 110 && last_t < 100)) {
        EXPECT_NEAR(f.t_valid - last_t, 1 / c.rate_hz, 1e-9);
      }
      last_t = f.t_valid;
      se += std::pow(f.p_W.x - f.truth_W.x, 2) + std::pow(f.p_W.y - f.truth_W.y, 2);
      ++n;
      EXPECT_NEAR(f.sigma.x, std::hypot(c.sigma_h, c.correlated_h), 1e-12);
    }
    EXPECT_EQ(in_outage, 0);
    EXPECT_EQ(n, std::lround(600 * c.rate_hz) - std::lround(10 * c.rate_hz) + 1);
    const double rms_axis = std::sqrt(se / (2.0 * static_cast<double>(n)));
    const double expect = std::hypot(c.sigma_h, c.correlated_h);
    EXPECT_NEAR(rms_axis, expect, 0.25 * expect) << profile;
  }
}

TEST(FixSimulator, WalksItsCircleAtTheConfiguredSpeed) {
  FixSimulatorConfig c = FixSimulatorConfig::Preset("rtk");
  FixSimulator s(c);
  double len = 0;
  Vec3 prev = s.Truth(0);
  for (int k = 1; k <= 2000; ++k) {  // 200 s = 10 stop-and-go periods
    const Vec3 p = s.Truth(0.1 * k);
    len += std::hypot(p.x - prev.x, p.y - prev.y);
    EXPECT_NEAR(std::hypot(p.x - c.centre_W.x, p.y - c.centre_W.y), c.radius, 1e-9);
    prev = p;
  }
  EXPECT_NEAR(len / 200, c.speed, 0.01);
  // Velocity is the derivative of the position.
  const double t = 37.3, h = 1e-4;
  const Vec3 v = s.TruthVelocity(t), a = s.Truth(t - h), b = s.Truth(t + h);
  EXPECT_NEAR(v.x, (b.x - a.x) / (2 * h), 1e-6);
  EXPECT_NEAR(v.y, (b.y - a.y) / (2 * h), 1e-6);
}

TEST(FixSimulator, BadConfigurationNamesTheKey) {
  FixSimulatorConfig c;
  c.rate_hz = 50;
  try {
    FixSimulator s(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sim.rate_hz"), std::string::npos);
  }
  EXPECT_THROW(FixSimulatorConfig::Preset("ppp"), std::invalid_argument);
}

}  // namespace
}  // namespace mocap::positioning
