// The root from the body (BodyRoot): foot contact against the simulator's contacts, feet that
// stand on the ground and do not skate, a root without steps, the slow correction by fixes, and a
// wearer standing still with noisy DGPS. The postures come from the real per-sensor chain: a
// simulated wearer's 15 MARG sensors (true readings with white noise, random mountings) through
// WearerTracker, the reference pose captured while standing.
#include "mocap/fusion/body_root.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "mocap/body/joint_angles.h"
#include "mocap/fusion/wearer_tracker.h"
#include "mocap/io/line_reader.h"
#include "mocap/common/stats.h"
#include "mocap/positioning/root_filter.h"
#include "mocap/simulation/simulated_wearer.h"
#include "mocap/sensor/simulator.h"

using namespace mocap;
using namespace mocap::fusion;
using namespace mocap::body;
using namespace mocap::sensor;
using namespace mocap::simulation;

namespace {

constexpr double kRate = 100;

const BvhClip& Clip(const std::string& gait) {
  static BvhClip walk = ParseBvh(io::ReadFile(std::string(MOCAP_SENSOR_DATA_DIR) + "/bvh/02_01.bvh"));
  static BvhClip run = ParseBvh(io::ReadFile(std::string(MOCAP_SENSOR_DATA_DIR) + "/bvh/09_01.bvh"));
  return gait == "walk" ? walk : run;
}

double Pct(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}

struct Trace {
  std::vector<double> t;
  std::vector<std::array<bool, 2>> truth, est;   // per foot
  std::vector<std::array<Vec3, 4>> pts;          // est contact points in W
  std::vector<std::array<bool, 4>> truth_pt;     // the true point stands
  std::vector<std::array<Vec3, 4>> pts_true;     // the true contact points
  std::vector<Vec3> root, root_true;
  std::vector<BodyRoot::Out> out;
  std::array<double, body::kNumJoints> flexion_se{};  // squared flexion error per joint while moving, deg^2
  std::array<double, body::kNumJoints> abduction_se{}, rotation_se{};
  int hinges_aligned = 0;
  long flexion_n = 0;
  double gait_start = 0;
};

struct Options {
  std::string gait = "walk";
  double seconds = 20;          // of gait
  double fix_sigma_h = NAN;     // a noisy position source (DGPS-like, 5 Hz); NaN: none after the first
  double fix_sigma_v = 1.0;
  bool ground_from_fixes = false;
  bool stand_only = false;
  body::StandingPosture standing = body::StandingPosture::Neutral();  // what the wearer stands in
  body::StandingPosture assumed = body::StandingPosture::Neutral();   // what the capture assumes
  double hinge_after = NAN;  // s of gait whose knee rates refine the knees' alignment (NaN: none)
  double rise_speed = BodyRootParams{}.rise_speed;
  uint64_t seed = 1;
};

// The true contact points (heel, toe of each foot) at t, from the body model posed with the
// simulator's true orientations at its true root.
std::array<Vec3, 4> TruePoints(const SimulatedWearer& w, const BodyModel& body, double t) {
  const SegmentArray q = w.Truth(t);
  return ContactPoints(body, q, body.Forward(q, w.Root(t)));
}

Trace Simulate(const Options& o) {
  WearerScript script;
  script.start_W = {3, -2, 0};
  script.heading = 0.6;
  script.turn_radius = o.gait == "walk" ? 8 : 14;
  script.stand_s = o.stand_only ? o.seconds + 5 : 3;
  script.transition_s = 2;
  script.gait_s = o.seconds + 5;
  script.standing = o.standing;
  const SimulatedWearer w(Clip(o.gait), script, o.gait == "walk" ? 0.9 : 0.55, o.gait == "walk" ? 1.4 : 0.9);
  const BodyModel body(w.fit().dims);
  TrackerParams tp;
  tp.declination = SiteField{}.declination_deg * M_PI / 180;  // the simulated site's, as configured
  WearerTracker tracker(w.fit().dims, tp);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  std::vector<std::unique_ptr<Motion>> motions;
  std::vector<std::unique_ptr<MargSimulator>> sims;
  for (int i = 0; i < kNumSegments; ++i) {
    const Quat mount = Normalized(Quat{n01(rng), n01(rng), n01(rng), n01(rng)});
    motions.push_back(w.SensorMotion(static_cast<Segment>(i), mount));
    SimulatorConfig cfg;
    cfg.errors = ErrorModel::Ideal();
    sims.push_back(std::make_unique<MargSimulator>(*motions.back(), cfg));
  }
  BodyRootParams bp;
  bp.ground_from_fixes = o.ground_from_fixes;
  bp.rise_speed = o.rise_speed;
  BodyRoot root(body, bp);
  positioning::RootFilter rf;
  Trace tr;
  tr.gait_start = w.gait_start();
  // Standing only: captured after 2 s, then `seconds` more standing.
  const double t_capture = o.stand_only ? 2 : script.stand_s - 1;
  const double t_end = o.stand_only ? t_capture + o.seconds : script.stand_s + script.transition_s + o.seconds;
  bool captured = false;
  std::array<std::array<std::vector<Vec3>, 2>, 2> hinge_g;  // [side][thigh, shank]
  bool hinge_done = false;
  double next_fix = t_capture + 0.5;
  int64_t seq = 0;
  for (long k = 0; k / kRate < t_end; ++k, ++seq) {
    const double t = k / kRate;
    const int64_t ut = static_cast<int64_t>(std::llround(t * 1e6));
    for (int i = 0; i < kNumSegments; ++i) {
      const MargSimulator::Truth x = sims[static_cast<size_t>(i)]->TruthAt(t);
      SegmentSample s;
      s.utime = ut;
      s.seq = seq;
      // The rate over the sample interval (exactly the rotation since the last sample), as a MEMS
      // gyro behind its low-pass reports it.
      const Vec3 rate = k == 0 ? x.gyro
                               : kRate * ToRotationVector(Conj(motions[static_cast<size_t>(i)]->At(t - 1 / kRate).q_WS) * x.motion.q_WS);
      s.gyro = rate + 0.005 * Vec3{n01(rng), n01(rng), n01(rng)};              // rad/s
      s.accel = x.specific_force + 0.02 * Vec3{n01(rng), n01(rng), n01(rng)};  // m/s^2
      s.mag = x.field + 0.1 * Vec3{n01(rng), n01(rng), n01(rng)};              // uT
      tracker.Add(static_cast<Segment>(i), s);
    }
    if (!captured && t >= t_capture) {
      tracker.CaptureReferencePose(script.heading, o.assumed);
      captured = true;
    }
    if (!captured) continue;
    const PostureOut p = tracker.PostureAt(ut, ut, {0, 0, 0});
    const Vec3 a_pelvis = tracker.AccelerationAt(Segment::kPelvis, ut);
    // The position source as mocap-fusiond feeds it: the fixes (5 Hz) smoothed by the root
    // filter, its estimate at every posture; without fix noise, one exact fix places the wearer.
    Vec3 target{NAN, NAN, NAN};
    if (t >= next_fix) {
      next_fix += 0.2;
      const Vec3 r = w.Root(t);
      if (std::isfinite(o.fix_sigma_h)) {
        const double sh = o.fix_sigma_h;
        rf.AddFix(r + Vec3{sh * n01(rng), sh * n01(rng), o.fix_sigma_v * n01(rng)}, {sh, sh, o.fix_sigma_v}, ut, ut);
        root.AddGroundFix(ut, r.z + o.fix_sigma_v * n01(rng));
      } else if (!root.last().known) {
        target = r;
      }
    }
    double target_sigma = NAN;
    if (rf.accepted() > 0) {
      const positioning::RootFilter::Out e = rf.At(ut);
      target = e.p_W;
      target_sigma = std::max(e.sigma.x, e.sigma.y);
    }
    const BodyRoot::Out out = root.Update(ut, p.q_WS, p.joints, a_pelvis, target, target_sigma);
    // Functional calibration of the knees: their sensors' rates over the first seconds of gait.
    if (std::isfinite(o.hinge_after) && t >= w.gait_start() && t < w.gait_start() + o.hinge_after) {
      for (int side = 0; side < 2; ++side) {
        hinge_g[side][0].push_back(tracker.LastRate(side ? Segment::kRightThigh : Segment::kLeftThigh));
        hinge_g[side][1].push_back(tracker.LastRate(side ? Segment::kRightShank : Segment::kLeftShank));
      }
    } else if (std::isfinite(o.hinge_after) && !hinge_done && t >= w.gait_start() + o.hinge_after) {
      hinge_done = true;
      for (int side = 0; side < 2; ++side)
        tr.hinges_aligned += tracker.AlignToHinge(side ? Segment::kRightThigh : Segment::kLeftThigh,
                                                  side ? Segment::kRightShank : Segment::kLeftShank, hinge_g[side][0], hinge_g[side][1]);
    }
    if (t > w.gait_start() + 1 + (std::isfinite(o.hinge_after) ? o.hinge_after : 0)) {
      const SegmentArray tq = w.Truth(t);
      for (int j = 0; j < body::kNumJoints; ++j) {
        const body::Joint jt = static_cast<body::Joint>(j);
        const int pa = static_cast<int>(body::JointParent(jt)), ch = static_cast<int>(body::JointChild(jt));
        const double e = body::ComputeJointAngles(jt, p.q_WS[pa], p.q_WS[ch]).flexion - body::ComputeJointAngles(jt, tq[pa], tq[ch]).flexion;
        tr.flexion_se[static_cast<size_t>(j)] += e * e;
        const body::JointAngles ea = body::ComputeJointAngles(jt, p.q_WS[pa], p.q_WS[ch]), ta = body::ComputeJointAngles(jt, tq[pa], tq[ch]);
        tr.abduction_se[static_cast<size_t>(j)] += (ea.abduction - ta.abduction) * (ea.abduction - ta.abduction);
        tr.rotation_se[static_cast<size_t>(j)] += (ea.rotation - ta.rotation) * (ea.rotation - ta.rotation);
      }
      ++tr.flexion_n;
    }
    tr.t.push_back(t);
    tr.est.push_back({out.left_contact, out.right_contact});
    tr.out.push_back(out);
    std::array<Vec3, 4> pts = ContactPoints(body, p.q_WS, p.joints);
    for (Vec3& v : pts) v += out.p_W_root;
    tr.pts.push_back(pts);
    tr.root.push_back(out.p_W_root);
    tr.root_true.push_back(w.Root(t));
    const auto a = TruePoints(w, body, t - 0.005), b = TruePoints(w, body, t + 0.005);
    std::array<bool, 4> st{};
    // The simulator's contacts, by the rule the detector applies to its estimates: a point stands
    // from slower than contact_speed until faster than release_speed (over +-5 ms).
    for (int j = 0; j < 4; ++j) {
      const double v = Norm(b[j] - a[j]) / 0.01;
      const bool was = !tr.truth_pt.empty() && tr.truth_pt.back()[j];
      st[j] = was ? v <= bp.release_speed : v < bp.contact_speed;
    }
    tr.truth_pt.push_back(st);
    tr.truth.push_back({st[0] || st[1], st[2] || st[3]});
    tr.pts_true.push_back(TruePoints(w, body, t));
  }
  // The true contacts without flicker (a heel's speed hovers about the threshold for a few ms as
  // it lands): gaps and contacts shorter than 40 ms are merged away.
  for (int f = 0; f < 2; ++f)
    for (bool value : {false, true}) {
      size_t k = 0;
      while (k < tr.truth.size()) {
        if (tr.truth[k][f] != value) { ++k; continue; }
        size_t e = k;
        while (e < tr.truth.size() && tr.truth[e][f] == value) ++e;
        if (k > 0 && e < tr.truth.size() && e - k < 4)
          for (size_t i = k; i < e; ++i) tr.truth[i][f] = !value;
        k = e;
      }
    }
  return tr;
}

// Contact onsets and ends of one foot: the sample index where the state changes.
std::vector<std::pair<long, bool>> Events(const Trace& tr, bool truth, int foot, double from) {
  std::vector<std::pair<long, bool>> e;
  const auto& s = truth ? tr.truth : tr.est;
  for (size_t k = 1; k < s.size(); ++k)
    if (tr.t[k] >= from && s[k][foot] != s[k - 1][foot]) e.emplace_back(static_cast<long>(k), s[k][foot]);
  return e;
}

struct Scores {
  double timing_max = 0, timing_p90 = 0;  // samples, |est - true| per true contact event
  long true_events = 0, est_events = 0;
  double stance_height_p95_cm = 0, skating_cm_s = 0, true_skating_cm_s = 0, jitter_p99_cm = 0, true_jitter_p99_cm = 0, vertical_rms_cm = 0;
};

Scores Score(const Trace& tr) {
  Scores s;
  const double from = tr.gait_start + 1;
  std::vector<double> dt;
  for (int f = 0; f < 2; ++f) {
    const auto te = Events(tr, true, f, from), ee = Events(tr, false, f, from);
    s.true_events += static_cast<long>(te.size());
    s.est_events += static_cast<long>(ee.size());
    for (const auto& [k, on] : te) {
      long best = 1000;
      for (const auto& [j, on2] : ee)
        if (on2 == on) best = std::min(best, std::labs(j - k));
      dt.push_back(static_cast<double>(best));
    }
  }
  s.timing_max = dt.empty() ? NAN : *std::max_element(dt.begin(), dt.end());
  s.timing_p90 = Pct(dt, 0.9);
  std::vector<double> h, v, vt, jit, jit_true;
  double vz = 0;
  long n = 0;
  for (size_t k = 2; k < tr.t.size(); ++k) {
    if (tr.t[k] < from) continue;
    for (int j = 0; j < 4; ++j) {
      // A point that stands, as mocap-demo scores it: in the truth, the lower point of its foot,
      // within 2 cm of the ground and slower than 10 cm/s (each axis).
      if (k + 1 >= tr.t.size()) continue;
      const int other = j ^ 1;
      if (-tr.pts_true[k][other].z < -tr.pts_true[k][j].z || -tr.pts_true[k][j].z > 0.02) continue;
      const Vec3 tv = (0.5 * kRate) * (tr.pts_true[k + 1][j] - tr.pts_true[k - 1][j]);
      if (std::hypot(tv.x, tv.y) > 0.10 || std::fabs(tv.z) > 0.10) continue;
      h.push_back(100 * std::fabs(tr.pts[k][j].z - tr.pts_true[k][j].z));
      v.push_back(100 * std::hypot(tr.pts[k][j].x - tr.pts[k - 1][j].x, tr.pts[k][j].y - tr.pts[k - 1][j].y) * kRate);
      vt.push_back(100 * std::hypot(tr.pts_true[k][j].x - tr.pts_true[k - 1][j].x, tr.pts_true[k][j].y - tr.pts_true[k - 1][j].y) * kRate);
    }
    jit.push_back(100 * Norm(SecondDifference(tr.t[k - 2], tr.root[k - 2], tr.t[k - 1], tr.root[k - 1], tr.t[k], tr.root[k])));
    jit_true.push_back(100 * Norm(SecondDifference(tr.t[k - 2], tr.root_true[k - 2], tr.t[k - 1], tr.root_true[k - 1], tr.t[k], tr.root_true[k])));
    vz += (tr.root[k].z - tr.root_true[k].z) * (tr.root[k].z - tr.root_true[k].z);
    ++n;
  }
  s.stance_height_p95_cm = Pct(h, 0.95);
  s.skating_cm_s = Pct(v, 0.5);
  s.true_skating_cm_s = Pct(vt, 0.5);
  s.jitter_p99_cm = Pct(jit, 0.99);
  s.true_jitter_p99_cm = Pct(jit_true, 0.99);
  s.vertical_rms_cm = 100 * std::sqrt(vz / std::max(1L, n));
  return s;
}

void Print(const char* what, const Scores& s) {
  std::printf("%s: contact events %ld true / %ld est, timing max %.0f p90 %.0f samples; stance height p95 %.2f cm, "
              "skating %.2f cm/s (the clip's own %.2f), jitter p99 %.3f cm (the clip's %.3f), vertical RMS %.2f cm\n",
              what, s.true_events, s.est_events, s.timing_max, s.timing_p90, s.stance_height_p95_cm, s.skating_cm_s, s.true_skating_cm_s,
              s.jitter_p99_cm, s.true_jitter_p99_cm, s.vertical_rms_cm);
}

}  // namespace

// The simulator's contacts (a heel or toe standing, by the same speed rule over the true motion)
// against the detector's on the estimated postures: every onset and end within 2 samples, and the
// feet, the skating and the root scored as mocap-demo scores them (targets of the issue: stance
// feet within 3 cm, skating <= 2 cm/s, root jitter p99 <= 1 cm, vertical root error <= 5 cm).
// The figures are deterministic (seeded); the margins are small.
TEST(BodyRoot, FootContactOfAWalkWithinTwoSamples) {
  Options o;
  const Scores s = Score(Simulate(o));
  Print("walk", s);
  EXPECT_GE(s.true_events, 60);
  EXPECT_LE(s.est_events, s.true_events + 4);  // no flicker
  EXPECT_LE(s.timing_max, 2);
  EXPECT_LT(s.stance_height_p95_cm, 3.0);
  EXPECT_LT(s.skating_cm_s, 2.0);
  EXPECT_LT(s.jitter_p99_cm, 1.0);
  EXPECT_LT(s.vertical_rms_cm, 5.0);
}

TEST(BodyRoot, FootContactOfARunWithinTwoSamples) {
  Options o;
  o.gait = "run";
  const Scores s = Score(Simulate(o));
  Print("run", s);
  EXPECT_GE(s.true_events, 90);
  EXPECT_LE(s.est_events, s.true_events + 12);
  EXPECT_LE(s.timing_max, 2);
  EXPECT_LT(s.stance_height_p95_cm, 3.0);
  EXPECT_LT(s.skating_cm_s, 2.5);
  EXPECT_LT(s.jitter_p99_cm, 1.0);
  EXPECT_LT(s.vertical_rms_cm, 5.0);
}

// A point rising over the ground is leaving it: without that rule (rise_speed 0) the toe at
// push-off, slower than release_speed for most of its rise, held the root down by its weight, a
// runner's flight began too low and too slow, and each landing foot stood off the ground until
// it settled (run: stance height p95 1.63 cm, vertical RMS 1.33 cm; with it 1.27, 0.63; walk 1.25
// / 0.56 against 0.71 / 0.33).
TEST(BodyRoot, ARisingToeLeavesTheGroundSoTheFlightBeginsWhereItShould) {
  for (const char* gait : {"run", "walk"}) {
    Options o;
    o.gait = gait;
    const Scores on = Score(Simulate(o));
    o.rise_speed = 0;
    const Scores off = Score(Simulate(o));
    std::printf("%s: stance height p95 %.2f cm (without the rise rule %.2f), vertical RMS %.2f (%.2f) cm, jitter p99 %.3f (%.3f) cm\n",
                gait, on.stance_height_p95_cm, off.stance_height_p95_cm, on.vertical_rms_cm, off.vertical_rms_cm, on.jitter_p99_cm,
                off.jitter_p99_cm);
    EXPECT_LT(on.stance_height_p95_cm, 0.85 * off.stance_height_p95_cm);
    EXPECT_LT(on.vertical_rms_cm, 0.65 * off.vertical_rms_cm);
    EXPECT_LE(on.jitter_p99_cm, off.jitter_p99_cm);
    EXPECT_LE(on.timing_max, 2);
  }
}

// Other draws of the mountings and the sensor noise: the detector is not fitted to one.
TEST(BodyRoot, FootContactHoldsForOtherSeeds) {
  for (uint64_t seed : {7, 19}) {
    for (const char* gait : {"walk", "run"}) {
      Options o;
      o.gait = gait;
      o.seed = seed;
      o.seconds = 12;
      const Scores s = Score(Simulate(o));
      Print(gait, s);
      EXPECT_LE(s.timing_max, 3) << gait << " seed " << seed;
      EXPECT_LT(s.stance_height_p95_cm, 3.5) << gait << " seed " << seed;
      EXPECT_LT(s.jitter_p99_cm, 1.2) << gait << " seed " << seed;
    }
  }
}

// A wearer standing still for 20 s, a DGPS-like source (0.5 m horizontal noise, 5 Hz): the feet
// stay on the ground and in place, the root does not jitter, and the fixes pull it towards them
// slowly (a filter, not a snap).
TEST(BodyRoot, StandingStillWithNoisyDgpsStaysOnTheGroundWithoutJitter) {
  Options o;
  o.stand_only = true;
  o.seconds = 20;
  o.fix_sigma_h = 0.5;
  const Trace tr = Simulate(o);
  ASSERT_GT(tr.t.size(), 1500u);
  double worst_height = 0, worst_jit = 0, worst_step = 0;
  size_t placed = 0;  // the first posture placed by the source (before it: the site origin, unknown)
  while (placed < tr.out.size() && !tr.out[placed].known) ++placed;
  ASSERT_LT(placed, 100u);
  for (size_t k = placed + 2; k < tr.t.size(); ++k) {
    for (int j = 0; j < 4; ++j) worst_height = std::max(worst_height, std::fabs(tr.pts[k][j].z - tr.pts_true[k][j].z));
    const double jk = Norm(tr.root[k] - 2.0 * tr.root[k - 1] + tr.root[k - 2]);
    worst_jit = std::max(worst_jit, jk);
    worst_step = std::max(worst_step, Norm(tr.root[k] - tr.root[k - 1]));
  }
  const Vec3 err = tr.root.back() - tr.root_true.back();
  std::printf("standing: feet within %.2f cm of the ground, root second difference <= %.4f cm, step <= %.3f cm, "
              "horizontal error at the end %.2f m\n", 100 * worst_height, 100 * worst_jit, 100 * worst_step, std::hypot(err.x, err.y));
  EXPECT_LT(worst_height, 0.01);
  EXPECT_LT(worst_jit, 0.001);   // 1 mm: no step at the fix rate
  EXPECT_LT(worst_step, 0.002);  // 2 mm per posture: 0.2 m/s at most while correcting
  EXPECT_LT(std::hypot(err.x, err.y), 0.5);
}

// The ground from the fixes (ground_from_fixes): a 1 m-sigma vertical averaged over the stand.
TEST(BodyRoot, TheGroundFromTheFixesAveragesTheirVertical) {
  Options o;
  o.stand_only = true;
  o.seconds = 20;
  o.fix_sigma_h = 0.3;
  o.ground_from_fixes = true;
  const Trace tr = Simulate(o);
  const double dz = tr.root.back().z - tr.root_true.back().z;
  std::printf("ground from the fixes: root height error %.3f m after %.0f s of 5 Hz fixes\n", dz, o.seconds);
  EXPECT_LT(std::fabs(dz), 0.35);  // 1 m / sqrt(~97 fixes) = 0.1 m: 3.5 sigma
}

TEST(BodyRoot, BadParametersNameTheirKey) {
  const BodyModel body(BodyDimensions::FromHeight(1.75));
  BodyRootParams p;
  p.release_speed = 0.1;
  try {
    BodyRoot r(body, p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("root.release_speed"), std::string::npos) << e.what();
  }
  p = {};
  p.ground_z = NAN;
  EXPECT_THROW(BodyRoot(body, p), std::invalid_argument);
}

// Without a trunk sensor the root is predicted at constant velocity; before any position the
// wearer stands over the site origin, unknown; the first estimate places it, later ones pull.
TEST(BodyRoot, PlacedByTheFirstEstimateAndPulledByTheNext) {
  const BodyModel body(BodyDimensions::FromHeight(1.75));
  BodyRoot r(body);
  SegmentArray q;
  q.fill(Quat::Identity());
  const Joints rel = body.Forward(q, {0, 0, 0});
  const Vec3 none{NAN, NAN, NAN};
  BodyRoot::Out o = r.Update(1000000, q, rel, none, none);
  EXPECT_FALSE(o.known);
  EXPECT_NEAR(o.p_W_root.x, 0, 1e-12);
  EXPECT_NEAR(o.p_W_root.y, 0, 1e-12);
  double sole = -1e9;
  for (const Vec3& p : ContactPoints(body, q, rel)) sole = std::max(sole, p.z);
  EXPECT_NEAR(o.p_W_root.z + sole, 0, 1e-12);  // the soles on the ground
  EXPECT_TRUE(o.left_contact && o.right_contact);
  o = r.Update(1010000, q, rel, none, {10, -5, 0});
  EXPECT_TRUE(o.known);
  EXPECT_NEAR(o.p_W_root.x, 10, 1e-9);
  EXPECT_NEAR(o.p_W_root.y, -5, 1e-9);
  o = r.Update(1020000, q, rel, none, {11, -5, 0}, 1.0);  // 1 m off (sigma 1 m): pulled at 1 m / 20 s from now on
  EXPECT_GT(o.p_W_root.x, 10);
  EXPECT_LT(o.p_W_root.x, 10 + 0.01 / BodyRootParams{}.fix_time_constant);  // its rate rises smoothly to 1 m / 8 s
  const double x = o.p_W_root.x;
  o = r.Update(1030000, q, rel, none, none);  // no estimate now: the pull goes on
  EXPECT_GT(o.p_W_root.x - x, x - 10);
  EXPECT_EQ(r.Update(1020000, q, rel, none, none).p_W_root.x, o.p_W_root.x);  // a repeat changes nothing
}

// Walking with a DGPS-like source: its corrections (the clip's own stance feet slide 5 % of the
// distance, which the kinematics cannot know) are paid in double support, so the feet still do
// not skate and the root has no steps; the horizontal error stays bounded.
TEST(BodyRoot, WalkingAndRunningWithNoisyDgpsTheFeetDoNotSkate) {
  for (const char* gait : {"walk", "run"}) {
    Options o;
    o.gait = gait;
    o.fix_sigma_h = 0.5;
    const Trace tr = Simulate(o);
    const Scores s = Score(tr);
    Print((std::string(gait) + " with DGPS").c_str(), s);
    double worst = 0;
    for (size_t k = 0; k < tr.t.size(); ++k)
      if (tr.t[k] > tr.gait_start + 5) worst = std::max(worst, std::hypot(tr.root[k].x - tr.root_true[k].x, tr.root[k].y - tr.root_true[k].y));
    std::printf("%s with DGPS: horizontal root error <= %.2f m after 5 s of gait\n", gait, worst);
    // The run: 2.65 cm/s, the truth's own contact point 2.59 by this rule (2.38 with session 10's
    // tilt filter, which rejected the impacts with a time constant lengthened to ~20 s).
    EXPECT_LT(s.skating_cm_s, gait[0] == 'w' ? 2.5 : 2.9) << gait;
    EXPECT_LT(s.jitter_p99_cm, 1.0) << gait;
    EXPECT_LT(s.stance_height_p95_cm, 3.0) << gait;
    EXPECT_LT(worst, gait[0] == 'w' ? 2.0 : 4.0) << gait;
  }
}

// The reference capture assumes a standing posture; people stand with a few degrees of hip and
// knee flexion, never exactly. Standing postures drawn at random about the neutral one (each
// angle +-3 deg, 1 sigma; random mountings): the neutral assumption against the paper's zero
// pose, as the joints' flexion RMS error while walking.
TEST(Calibration, TheNeutralCaptureAgainstRandomStandingPostures) {
  std::mt19937_64 rng(2024);
  std::normal_distribution<double> d(0, 3);
  const body::Joint joints[] = {body::Joint::kLeftHip, body::Joint::kRightHip, body::Joint::kLeftKnee, body::Joint::kRightKnee,
                                body::Joint::kLeftAnkle, body::Joint::kRightAnkle, body::Joint::kLeftElbow, body::Joint::kRightElbow};
  double sum_zero = 0, sum_neutral = 0;
  int n = 0;
  for (int k = 0; k < 6; ++k) {
    body::StandingPosture st = body::StandingPosture::Neutral();
    st.hip_flexion += d(rng), st.knee_flexion += d(rng), st.ankle_dorsiflexion += d(rng), st.elbow_flexion += d(rng);
    double rms[2] = {0, 0};
    for (int a = 0; a < 2; ++a) {
      Options o;
      o.seconds = 6;
      o.seed = 100 + static_cast<uint64_t>(k);
      o.standing = st;
      o.assumed = a == 0 ? body::StandingPosture::Zero() : body::StandingPosture::Neutral();
      const Trace tr = Simulate(o);
      double se = 0;
      for (body::Joint j : joints) se += tr.flexion_se[static_cast<size_t>(j)] / std::max(1L, tr.flexion_n);
      rms[a] = std::sqrt(se / 8);
    }
    std::printf("standing hip %.1f knee %.1f ankle %.1f elbow %.1f: flexion RMS %.2f deg with the zero pose, %.2f with the neutral\n",
                st.hip_flexion, st.knee_flexion, st.ankle_dorsiflexion, st.elbow_flexion, rms[0], rms[1]);
    sum_zero += rms[0], sum_neutral += rms[1];
    ++n;
  }
  std::printf("mean flexion RMS: zero pose %.2f deg, neutral %.2f deg\n", sum_zero / n, sum_neutral / n);
  EXPECT_LT(sum_neutral, 0.75 * sum_zero);
}

// Standing with the shanks turned against the thighs (+-6 deg, 1 sigma; the capture assumes 0):
// the captured shank frames stay turned, a constant knee rotation error while walking (and a little
// ab/adduction). The functional calibration from the first 4 s of the walk's knee rates
// (hinge_axis.h) makes the thighs' and shanks' lateral axes the knees' hinge axes again.
TEST(Calibration, TheKneeHingeFromWalkingRemovesTheStandingRotation) {
  std::mt19937_64 rng(77);
  std::normal_distribution<double> d(0, 6);
  const body::Joint knees[] = {body::Joint::kLeftKnee, body::Joint::kRightKnee};
  double sum[2][2] = {};  // [capture only, + hinge][abduction, rotation]
  for (int k = 0; k < 4; ++k) {
    body::StandingPosture st = body::StandingPosture::Neutral();
    st.knee_rotation = d(rng);
    for (int a = 0; a < 2; ++a) {
      Options o;
      o.seconds = 10;
      o.seed = 300 + static_cast<uint64_t>(k);
      o.standing = st;
      if (a == 1) o.hinge_after = 4;
      const Trace tr = Simulate(o);
      if (a == 1) {
        EXPECT_EQ(tr.hinges_aligned, 2);
      }
      double ab = 0, rot = 0;
      for (body::Joint j : knees) {
        ab += tr.abduction_se[static_cast<size_t>(j)] / std::max(1L, tr.flexion_n);
        rot += tr.rotation_se[static_cast<size_t>(j)] / std::max(1L, tr.flexion_n);
      }
      sum[a][0] += std::sqrt(ab / 2), sum[a][1] += std::sqrt(rot / 2);
      std::printf("knee rotation %.1f deg standing, %s: knee abduction RMS %.2f deg, rotation RMS %.2f deg\n", st.knee_rotation,
                  a ? "capture + knee hinges" : "capture only", std::sqrt(ab / 2), std::sqrt(rot / 2));
    }
  }
  std::printf("mean knee abduction / rotation RMS: capture only %.2f / %.2f deg, with the hinges %.2f / %.2f deg\n", sum[0][0] / 4,
              sum[0][1] / 4, sum[1][0] / 4, sum[1][1] / 4);
  EXPECT_LT(sum[1][1], 0.2 * sum[0][1]);     // the rotation error gone
  EXPECT_LT(sum[1][0], sum[0][0] + 4 * 0.3);  // ab/adduction no more than 0.3 deg worse (the axes' noise)
}
