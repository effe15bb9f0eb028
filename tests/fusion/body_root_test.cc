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

#include "mocap/fusion/wearer_tracker.h"
#include "mocap/io/line_reader.h"
#include "mocap/sensor/simulated_wearer.h"
#include "mocap/sensor/simulator.h"

using namespace mocap;
using namespace mocap::fusion;
using namespace mocap::sensor;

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
  std::vector<double> ground_true;               // the true lowest point's z while standing (the ground)
  double gait_start = 0;
};

struct Options {
  std::string gait = "walk";
  double seconds = 20;          // of gait
  double fix_sigma_h = NAN;     // a noisy position source (DGPS-like, 5 Hz); NaN: none after the first
  double fix_sigma_v = 1.0;
  bool ground_from_fixes = false;
  bool stand_only = false;
  bool truth_orientations = std::getenv("BODY_ROOT_TRUTH") != nullptr;  // exact orientations, no filters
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
  BodyRoot root(body, bp);
  Trace tr;
  tr.gait_start = w.gait_start();
  const double t_end = script.stand_s + (o.stand_only ? 0 : script.transition_s + o.seconds);
  const double t_capture = script.stand_s - 1;
  const double t_true_end = o.stand_only ? o.seconds : t_end;
  bool captured = false;
  double next_fix = t_capture + 0.5;
  int64_t seq = 0;
  for (long k = 0; k / kRate < std::min(t_end, t_true_end + 1e-9); ++k, ++seq) {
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
      tracker.CaptureReferencePose(script.heading);
      captured = true;
    }
    if (!captured) continue;
    PostureOut p = tracker.PostureAt(ut, ut, {0, 0, 0});
    Vec3 a_pelvis = tracker.AccelerationAt(Segment::kPelvis, ut);
    if (o.truth_orientations && !std::getenv("BODY_ROOT_TRUE_ACC_ONLY")) {
      p.q_WS = w.Truth(t);
      p.joints = body.Forward(p.q_WS, {0, 0, 0});
    }
    if (o.truth_orientations && !std::getenv("BODY_ROOT_TRUE_Q_ONLY")) {
      const MargSimulator::Truth x = sims[0]->TruthAt(t);
      a_pelvis = Rotate(x.motion.q_WS, x.specific_force) + Vec3{0, 0, fusion::kGravity};
    }
    if (std::getenv("BODY_ROOT_QERR") && t > w.gait_start() + 1) {
      static std::array<double, kNumSegments> se{}, re{};
      static std::array<Quat, kNumSegments> prev_err;
      static long n = 0;
      const SegmentArray tq = w.Truth(t);
      for (int i = 0; i < kNumSegments; ++i) {
        const Quat e = p.q_WS[i] * Conj(tq[i]);
        se[i] += std::pow(AngleBetween(p.q_WS[i], tq[i]), 2);
        if (n > 0) re[i] += std::pow(AngleBetween(e, prev_err[i]) * kRate, 2);
        prev_err[i] = e;
      }
      ++n;
      if (std::fabs(t - (t_end - 0.011)) < 0.005)
        for (int i = 0; i < kNumSegments; ++i)
          std::printf("%-12s err %.2f deg, error rate %.1f deg/s\n", std::string(SegmentName(static_cast<Segment>(i))).c_str(),
                      std::sqrt(se[i] / n) * 180 / M_PI, std::sqrt(re[i] / n) * 180 / M_PI);
    }
    Vec3 target{NAN, NAN, NAN};
    if (t >= next_fix) {
      next_fix += 0.2;
      const Vec3 r = w.Root(t);
      const double sh = std::isfinite(o.fix_sigma_h) ? o.fix_sigma_h : 0.0;
      if (std::isfinite(o.fix_sigma_h) || !root.last().known) {
        target = r + Vec3{sh * n01(rng), sh * n01(rng), 0};
        root.AddGroundFix(ut, r.z + o.fix_sigma_v * n01(rng));
      }
    }
    const BodyRoot::Out out = root.Update(ut, p.q_WS, p.joints, a_pelvis, target);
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
    const auto now = TruePoints(w, body, t);
    tr.pts_true.push_back(now);
    double lowest = -1e9;
    for (const Vec3& v : now) lowest = std::max(lowest, v.z);
    tr.ground_true.push_back(lowest);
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
  double stance_height_p95_cm = 0, skating_cm_s = 0, true_skating_cm_s = 0, jitter_p99_cm = 0, vertical_rms_cm = 0;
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
      if (std::getenv("BODY_ROOT_EVENTS")) {
        long signed_best = 1000;
        for (const auto& [j, on2] : ee)
          if (on2 == on && std::labs(j - k) < std::labs(signed_best)) signed_best = j - k;
        std::printf("foot %d t %.2f %s est %+ld\n", f, tr.t[static_cast<size_t>(k)], on ? "on " : "off", signed_best);
      }
    }
  }
  s.timing_max = dt.empty() ? NAN : *std::max_element(dt.begin(), dt.end());
  s.timing_p90 = Pct(dt, 0.9);
  std::vector<double> h, v, vt, jit;
  double vz = 0;
  long n = 0;
  for (size_t k = 2; k < tr.t.size(); ++k) {
    if (tr.t[k] < from) continue;
    for (int j = 0; j < 4; ++j) {
      // A point that stands (as mocap-demo scores it: the true point slower than 0.25 m/s).
      if (k + 1 >= tr.t.size() || Norm(tr.pts_true[k + 1][j] - tr.pts_true[k - 1][j]) * kRate / 2 >= 0.25) continue;
      h.push_back(100 * std::fabs(tr.pts[k][j].z - tr.pts_true[k][j].z));
      v.push_back(100 * std::hypot(tr.pts[k][j].x - tr.pts[k - 1][j].x, tr.pts[k][j].y - tr.pts[k - 1][j].y) * kRate);
      vt.push_back(100 * std::hypot(tr.pts_true[k][j].x - tr.pts_true[k - 1][j].x, tr.pts_true[k][j].y - tr.pts_true[k - 1][j].y) * kRate);
    }
    jit.push_back(100 * Norm(tr.root[k] - 2.0 * tr.root[k - 1] + tr.root[k - 2]));
    vz += (tr.root[k].z - tr.root_true[k].z) * (tr.root[k].z - tr.root_true[k].z);
    ++n;
  }
  s.stance_height_p95_cm = Pct(h, 0.95);
  s.skating_cm_s = Pct(v, 0.5);
  s.true_skating_cm_s = Pct(vt, 0.5);
  s.jitter_p99_cm = Pct(jit, 0.99);
  s.vertical_rms_cm = 100 * std::sqrt(vz / std::max(1L, n));
  return s;
}

void Print(const char* what, const Scores& s) {
  std::printf("%s: contact events %ld true / %ld est, timing max %.0f p90 %.0f samples; stance height p95 %.2f cm, "
              "skating %.2f cm/s (the clip's own %.2f), jitter p99 %.3f cm, vertical RMS %.2f cm\n",
              what, s.true_events, s.est_events, s.timing_max, s.timing_p90, s.stance_height_p95_cm, s.skating_cm_s, s.true_skating_cm_s,
              s.jitter_p99_cm, s.vertical_rms_cm);
}

}  // namespace

TEST(BodyRoot, FootContactOfAWalkWithinTwoSamples) {
  Options o;
  const Trace tr = Simulate(o);
  const Scores s = Score(tr);
  Print("walk", s);
  EXPECT_GT(s.true_events, 40);
  EXPECT_LE(s.timing_max, 2);
}

TEST(BodyRoot, FootContactOfARunWithinTwoSamples) {
  Options o;
  o.gait = "run";
  const Trace tr = Simulate(o);
  const Scores s = Score(tr);
  Print("run", s);
  EXPECT_GT(s.true_events, 40);
  EXPECT_LE(s.timing_max, 2);
}

TEST(BodyRoot, DISABLED_Dump) {
  Options o;
  o.gait = std::getenv("GAIT") ? std::getenv("GAIT") : "walk";
  const Trace tr = Simulate(o);
  for (size_t k = 0; k < tr.t.size(); k += 5)
    std::printf("%.2f est %d%d true %d%d root %.3f %.3f %.3f true %.3f %.3f %.3f gz %.3f\n", tr.t[k], tr.est[k][0], tr.est[k][1],
                tr.truth[k][0], tr.truth[k][1], tr.root[k].x, tr.root[k].y, tr.root[k].z, tr.root_true[k].x, tr.root_true[k].y,
                tr.root_true[k].z, tr.ground_true[k]);
}

TEST(BodyRoot, DISABLED_Speeds) {
  Options o;
  o.gait = std::getenv("GAIT") ? std::getenv("GAIT") : "walk";
  const Trace tr = Simulate(o);
  const double t0 = std::atof(std::getenv("T0")), t1 = std::atof(std::getenv("T1"));
  for (size_t k = 1; k + 1 < tr.t.size(); ++k) {
    if (tr.t[k] < t0 || tr.t[k] > t1) continue;
    std::printf("%.2f est %d%d true %d%d |", tr.t[k], tr.est[k][0], tr.est[k][1], tr.truth[k][0], tr.truth[k][1]);
    for (int j = 0; j < 4; ++j)
      std::printf(" %d%d %5.2f/%5.2f h%5.2f w%4.2f", tr.out[k].contact[j], tr.truth_pt[k][j], tr.out[k].speed[j],
                  Norm(tr.pts_true[k + 1][j] - tr.pts_true[k - 1][j]) * kRate / 2, tr.out[k].height[j], tr.out[k].weight[j]);
    std::printf("\n");
  }
}

TEST(BodyRoot, DISABLED_SpeedErrors) {
  Options o;
  o.gait = std::getenv("GAIT") ? std::getenv("GAIT") : "walk";
  const Trace tr = Simulate(o);
  double se = 0, ve = 0, vh = 0;
  long n = 0;
  for (size_t k = 2; k + 1 < tr.t.size(); ++k) {
    if (tr.t[k] < tr.gait_start + 1) continue;
    for (int j = 0; j < 4; ++j) {
      const double ts = Norm(tr.pts_true[k + 1][j] - tr.pts_true[k - 1][j]) * kRate / 2;
      if (ts > 1) continue;
      se += std::pow(tr.out[k].speed[j] - ts, 2);
    }
    const Vec3 vt = (tr.root_true[k + 1] - tr.root_true[k - 1]) * (kRate / 2);
    const Vec3 vest = (tr.root[k] - tr.root[k - 1]) * kRate;
    ve += std::pow(Norm(vest - vt), 2);
    vh += std::pow(std::hypot(vest.x, vest.y) - std::hypot(vt.x, vt.y), 2);
    ++n;
  }
  std::printf("point speed RMS err (slow points) %.3f m/s, root velocity RMS err %.3f m/s, horizontal speed err %.3f\n",
              std::sqrt(se / n / 2), std::sqrt(ve / n), std::sqrt(vh / n));
}

TEST(BodyRoot, DISABLED_RootVelocity) {
  Options o;
  o.gait = std::getenv("GAIT") ? std::getenv("GAIT") : "walk";
  const Trace tr = Simulate(o);
  const double t0 = std::atof(std::getenv("T0")), t1 = std::atof(std::getenv("T1"));
  for (size_t k = 2; k + 1 < tr.t.size(); ++k) {
    if (tr.t[k] < t0 || tr.t[k] > t1) continue;
    const Vec3 vt = (tr.root_true[k + 1] - tr.root_true[k - 1]) * (kRate / 2);
    const Vec3 vest = (tr.root[k] - tr.root[k - 1]) * kRate;
    std::printf("%.2f c %d%d%d%d w %.2f %.2f %.2f %.2f v est %6.3f %6.3f %6.3f true %6.3f %6.3f %6.3f\n", tr.t[k], tr.out[k].contact[0],
                tr.out[k].contact[1], tr.out[k].contact[2], tr.out[k].contact[3], tr.out[k].weight[0], tr.out[k].weight[1],
                tr.out[k].weight[2], tr.out[k].weight[3], vest.x, vest.y, vest.z, vt.x, vt.y, vt.z);
  }
}

TEST(BodyRoot, DISABLED_TruthCsv) {
  Options o;
  o.gait = std::getenv("GAIT") ? std::getenv("GAIT") : "walk";
  const Trace tr = Simulate(o);
  FILE* f = std::fopen(std::getenv("CSV"), "w");
  for (size_t k = 1; k + 1 < tr.t.size(); ++k) {
    if (tr.t[k] < tr.gait_start + 1) continue;
    std::fprintf(f, "%.3f", tr.t[k]);
    for (int j = 0; j < 4; ++j)
      std::fprintf(f, ",%.4f,%.4f,%.4f", Norm(tr.pts_true[k + 1][j] - tr.pts_true[k - 1][j]) * kRate / 2, tr.out[k].speed[j],
                   -tr.pts_true[k][j].z);
    std::fprintf(f, "\n");
  }
  std::fclose(f);
}
