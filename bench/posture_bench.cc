// mocap-posture-bench: posture accuracy on human motion. For each CMU-skeleton BVH clip a full
// simulated wearer: 15 sensors, each with its own drawn low-cost MEMS errors and a random mounting
// on its segment, each calibrated first by the guided procedure on a simulated session (the real
// calibration), then worn: 20 s standing in the reference pose (captured after 19 s, Eq. 26), a
// move into the clip's first frame (speeding up smoothly to its initial velocity, 3 s), then the clip; the leg
// sensors pass a magnetic disturbance. The
// samples go through the daemons' own code in-process, without the LCM transport: mocap-sensord's
// calibrator, the messages they publish (MARG, a DGPS receiver's FIX, the capture command) handed
// to mocap-fusiond's node (FusionNode, velocity aiding included) on the samples' clock, the
// postures it publishes scored. Scores against the clip:
// per-segment orientation RMSE (deg) and joint position error (cm, the body model's forward
// kinematics with the estimated against the true orientations; lengths measured from the clip).
//   mocap-posture-bench [--json FILE] [--arm] [--seed N] CLIP.bvh...
#include <algorithm>
#include <cmath>
#include <random>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "bench_support.h"
#include "fusion_node.h"
#include "mocap/common/flags.h"
#include "mocap/common/json.h"
#include "mocap/io/progress.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/fusion/attitude_params_table.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/positioning/fix_simulator.h"
#include "mocap/root_fix_t.hpp"
#include "sensord.h"
#include "mocap/io/line_reader.h"
#include "mocap/sensor/bvh.h"
#include "mocap/sensor/motion.h"
#include "mocap/simulation/simulated_wearer.h"
#include "mocap/simulation/stress_suite.h"
#include "mocap/sensor/simulator.h"
#include "mocap/fusion/body_root.h"

using namespace mocap;
using namespace mocap::sensor;
using namespace mocap::simulation;
using namespace mocap::fusion;

namespace {

constexpr double kRate = 100;
double kTransition = 3;  // s, --transition
constexpr double kHold = 20, kCaptureAt = 19;

struct ClipResult {
  std::string name;
  double duration = 0;
  std::array<double, body::kSegments> rmse{};
  double mean_rmse = 0, worst_rmse = 0, joint_cm = 0, joint_max_cm = 0;
  int segments = 0;
  // What a user sees (mocap-demo's scores, truth from the clip): the standing stature against the
  // clip's T-pose; while moving: |height| error of a standing heel or toe (p95), its horizontal
  // speed (median), the root's second difference per posture (p99), the root's vertical RMS.
  double stature_error_cm = NAN, stance_foot_height_p95_cm = NAN, stance_skating_cm_s = NAN,
         root_jitter_p99_cm = NAN, root_vertical_error_m = NAN;
};

int g_trace = -1;  // segment index to trace (--trace NAME)
std::string g_feet_csv;  // --feet-csv FILE: per posture, the feet's heights and contacts
bool g_velocity_aiding = true;  // --no-velocity-aiding
AttitudeParams g_attitude;  // -p NAME=VALUE

ClipResult RunClip(const std::string& path, bool arm_only, uint64_t seed) {
  const BvhClip clip = ParseBvh(io::ReadFile(path));
  ClipResult res;
  res.name = path.substr(path.rfind('/') + 1);
  // Body dimensions, segment frames and sensor points measured from the clip's skeleton (frame 1).
  CmuFit fit;
  try {
    fit = FitCmuSkeleton(clip, 1);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  const body::BodyDimensions& dims = fit.dims;
  const body::BodyModel body(dims);
  const auto& joint = fit.joint;
  const auto& A = fit.A;  // q_true = q_WJ A_s; the reference pose is q_WJ = A_s^-1
  std::vector<int> worn;
  for (int i = 0; i < body::kSegments; ++i) {
    const Segment s = static_cast<Segment>(i);
    if (!arm_only || s == Segment::kRightUpperArm || s == Segment::kRightForearm || s == Segment::kRightHand)
      worn.push_back(i);
  }
  // Standing in the neutral posture (what mocap-fusiond's capture assumes by default).
  const body::SegmentArray standing = body::StandingPosture::Neutral().Pose();
  std::vector<std::unique_ptr<BvhMotion>> clips;
  std::vector<std::unique_ptr<MountedMotion>> motions;  // a sensor worn on one BVH joint, mounted
  std::vector<std::unique_ptr<MargSimulator>> sims;
  std::vector<Calibration> cals;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  for (int i : worn) {
    const Segment s = static_cast<Segment>(i);
    clips.push_back(std::make_unique<BvhMotion>(clip, joint[i], fit.mid_J[i]));  // the sensor at mid-segment
    const Quat mount = Normalized(Quat{n01(rng), n01(rng), n01(rng), n01(rng)});
    // 20 s in the reference pose, the move into the clip's first frame, the clip.
    motions.push_back(std::make_unique<MountedMotion>(
        std::make_unique<WornJoint>(*clips.back(), standing[i] * Conj(A[i]), kHold, kTransition),
        mount));
    SimulatorConfig cfg;
    cfg.errors = std::getenv("MOCAP_BENCH_IDEAL") ? ErrorModel::Ideal() : ErrorModel::LowCostMems(seed * 100 + i);
    cfg.errors.gyro.bias_walk = 0.002 * M_PI / 180;
    cfg.seed = seed * 1000 + i;
    const bool leg = s >= Segment::kLeftThigh;
    const double t_mid = kHold + kTransition + 0.4 * clips.back()->duration();
    if (leg) cfg.disturbances.push_back({t_mid, t_mid + std::min(3.0, 0.3 * clips.back()->duration()), {0, 15, 10}, {}});
    cals.push_back(simulation::CalibrateSimulatedBoard(cfg.errors, cfg.seed + 7));
    sims.push_back(std::make_unique<MargSimulator>(*motions.back(), cfg));
  }
  // mocap-fusiond's own node, driven in-process by the samples' clock: the samples, fixes and the
  // capture command go in as the LCM messages the daemons send (Deliver), postures come out as
  // published (SetSink). Calibration: mocap-sensord's calibrator (flip detector included).
  struct Clock : NodeClock {
    int64_t now = 0;
    int64_t Wall() const override { return now; }
    int64_t Mono() const override { return now; }
  } clock;
  FusionConfig fc;
  fc.attitude = g_attitude;
  fc.declination_deg = SiteField{}.declination_deg;  // the site's declination, as configured
  fc.velocity_aiding = g_velocity_aiding;
  const std::string wearer = "bench";
  fc.wearers = {wearer};
  for (int i = 0; i < body::kSegments; ++i)
    fc.Set("wearer.bench.length." + std::string(SegmentName(static_cast<Segment>(i))), std::to_string(dims.length[i]), "bench");
  fc.Set("wearer.bench.hip_half_width", std::to_string(dims.hip_half_width), "bench");
  fc.Set("wearer.bench.shoulder_half_width", std::to_string(dims.shoulder_half_width), "bench");
  fc.Set("wearer.bench.foot_drop", std::to_string(dims.foot_drop), "bench");
  fc.Set("wearer.bench.hip_drop", std::to_string(dims.hip_drop), "bench");
  // The ground: the clip's floor, where its feet stand (the toe joints sit 2-5 cm above it).
  const double stance_h = ClipStanceHeight(clip, fit, 0, static_cast<int>(clip.frames.size()));
  fc.Set("root.ground", std::to_string(stance_h), "bench");
  fc.Validate();
  lcm::LCM lcm("memq://");
  FusionNode node(fc, &lcm, &clock);
  std::vector<body_posture_t> postures;
  node.SetSink([&](const std::string& ch, const void* data, int n) {
    if (ch != channels::Posture(wearer)) return;
    body_posture_t m;
    if (DecodeLcm(&m, data, static_cast<size_t>(n))) postures.push_back(m);
  });
  std::vector<uint8_t> buf;
  auto deliver = [&](const std::string& ch, const auto& msg) {
    buf.resize(static_cast<size_t>(msg.getEncodedSize()));
    msg.encode(buf.data(), 0, static_cast<int>(buf.size()));
    node.Deliver(ch, buf.data(), static_cast<int>(buf.size()));
  };
  std::vector<std::unique_ptr<sensord::Counters>> counters;
  std::vector<std::unique_ptr<sensord::Calibrator>> calibrators;
  for (size_t w = 0; w < worn.size(); ++w) {
    counters.push_back(std::make_unique<sensord::Counters>());
    calibrators.push_back(std::make_unique<sensord::Calibrator>(cals[w], true, counters.back().get()));
  }
  // A DGPS receiver on the wearer (the first worn segment's sensor point: the pelvis for the whole
  // body), as mocap-positiond publishes it: position and Doppler velocity, 5 Hz, 0.1 s late.
  const Motion& carrier = motions[0]->frame();
  positioning::FixSimulatorConfig gc = positioning::FixSimulatorConfig::Preset("dgps");
  gc.seed = seed * 77 + 5;
  gc.trajectory = [&carrier](double t) { return carrier.At(t).p_W; };
  gc.trajectory_velocity = [&carrier](double t) {
    constexpr double h = 0.005;
    return (1.0 / (2 * h)) * (carrier.At(t + h).p_W - carrier.At(std::max(0.0, t - h)).p_W);
  };
  positioning::FixSimulator gnss(gc);
  positioning::SimulatedFix fix = gnss.Next();
  constexpr int64_t kEpoch = 1'700'000'000'000'000;
  auto utime_of = [](double t) { return kEpoch + static_cast<int64_t>(std::llround(t * 1e6)); };
  const double t_end = motions[0]->duration();  // the clip's end (after the move into it: simulation::TransitionClock)
  bool captured = false;
  marg_sample_t m;
  m.wearer = wearer;
  for (long k = 0; k / kRate <= t_end; ++k) {
    const double t = k / kRate;
    const int64_t utime = utime_of(t);
    clock.now = utime + 300;  // delivered 0.3 ms after acquisition
    while (fix.t_available <= t) {
      root_fix_t f{};
      f.utime = utime_of(fix.t_valid);
      f.wearer = wearer;
      f.fix_type = root_fix_t::FIX_DGPS;
      f.antenna_segment = static_cast<int8_t>(worn[0]);
      for (int i = 0; i < 3; ++i) {
        f.p_local[i] = fix.p_W[i];
        f.sigma_local[i] = fix.sigma[i];
        f.v_local[i] = fix.v_W[i];
        f.lever_arm[i] = 0;
      }
      f.receive_utime = utime;
      f.latitude_deg = f.longitude_deg = f.height_m = NAN;
      deliver(channels::Fix(wearer), f);
      fix = gnss.Next();
    }
    for (size_t w = 0; w < worn.size(); ++w) {
      sensord::Acquired a;
      a.raw = sims[w]->Sample(t, kRate);
      a.utime = utime;
      const sensord::Calibrator::Out c = calibrators[w]->Apply(a, k ? 1.0 / kRate : 0.0);
      if (c.flip_detected_now) calibrators[w]->ResetFlip();
      sensord::FillMarg(a, c, k, &m);
      m.segment = static_cast<int8_t>(worn[w]);
      m.sensor_id = wearer + "-" + std::string(SegmentName(static_cast<Segment>(worn[w])));
      deliver(channels::Marg(wearer, static_cast<Segment>(worn[w])), m);
    }
    if (!captured && t >= kCaptureAt) {
      command_t cmd;
      cmd.utime = utime;
      cmd.command_id = 1;
      cmd.wearer = wearer;
      cmd.command = command_t::CMD_CAPTURE_REFERENCE_POSE;
      cmd.argument = "0";
      deliver(channels::Command(), cmd);
      captured = true;
    }
    node.Advance();
  }
  // Score every posture published after the move into the clip: each segment against the truth
  // at the posture's instant (utime; a late segment at its own sample: utime - segment_age_us).
  std::array<double, body::kSegments> se{};
  double joint_sum = 0, joint_max = 0;
  long n_eval = 0;
  for (const body_posture_t& p : postures) {
    const double t = (p.utime - kEpoch) * 1e-6;
    if (t < kHold + kTransition) continue;
    body::SegmentArray q_est, q_true;
    for (int i = 0; i < body::kSegments; ++i) {
      q_est[i] = Normalized(Quat{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]});
      q_true[i] = q_est[i];  // untracked segments follow the model's rule in both
    }
    for (size_t w = 0; w < worn.size(); ++w) {
      const int i = worn[w];
      const double ti = (p.utime - p.segment_age_us[i] - kEpoch) * 1e-6;
      q_true[i] = motions[w]->frame().At(ti).q_WS * A[i];
    }
    for (int i : worn) {
      const double e = AngleBetween(q_est[i], q_true[i]);
      se[i] += e * e;
      if (i == g_trace && n_eval % 25 == 0)
        std::fprintf(stderr, "trace %s t=%.2f err=%.2f deg\n", std::string(SegmentName(static_cast<Segment>(i))).c_str(),
                     t - kHold - kTransition, e * 180 / M_PI);
    }
    const body::Joints je = body.Forward(q_est, {0, 0, 0}), jt = body.Forward(q_true, {0, 0, 0});
    double js = 0;
    int nj = 0;
    for (int i : worn) {
      const double d = Norm(je.outboard[i] - jt.outboard[i]);
      js += d;
      joint_max = std::max(joint_max, d);
      ++nj;
    }
    joint_sum += js / nj;
    ++n_eval;
  }
  if (n_eval == 0) throw std::runtime_error(path + ": no postures to score");
  if (!arm_only) {
    // The clip's stature: frame 0 (its T-pose), the head's end over the lower toe.
    const double stature_true = ClipStature(clip);
    // The true root (the Hips joint) through the same timeline as the sensors.
    BvhMotion hips_clip(clip, joint[static_cast<int>(Segment::kPelvis)], {0, 0, 0});
    const WornJoint hips(hips_clip, standing[static_cast<int>(Segment::kPelvis)] * Conj(A[static_cast<int>(Segment::kPelvis)]), kHold,
                         kTransition);
    auto true_points = [&](double t) {
      body::SegmentArray q;
      for (size_t w = 0; w < worn.size(); ++w) q[worn[w]] = motions[w]->frame().At(t).q_WS * A[worn[w]];
      return body::ContactPoints(body, q, body.Forward(q, hips.At(t).p_W));
    };
    std::vector<double> stature, height, skate, jitter;
    const bool want_feet = !g_feet_csv.empty();
    std::string feet;  // the --feet-csv rows of this clip
    // The heels and toes of a published posture (its orientations and joints).
    auto points_of = [&](const body_posture_t& m) {
      body::SegmentArray q;
      body::Joints j;
      for (int i = 0; i < body::kSegments; ++i) {
        q[i] = Normalized(Quat{m.q_ws[i][0], m.q_ws[i][1], m.q_ws[i][2], m.q_ws[i][3]});
        j.inboard[i] = {m.p_w_inboard[i][0], m.p_w_inboard[i][1], m.p_w_inboard[i][2]};
        j.outboard[i] = {m.p_w_outboard[i][0], m.p_w_outboard[i][1], m.p_w_outboard[i][2]};
      }
      return body::ContactPoints(body, q, j);
    };
    double vz = 0;
    long nz = 0;
    const body_posture_t* prev = nullptr;
    std::array<Vec3, 3> roots{};
    long nroots = 0;
    std::array<double, 3> root_t{};
    for (const body_posture_t& p : postures) {
      const double t = (p.utime - kEpoch) * 1e-6;
      const int lf = static_cast<int>(Segment::kLeftFoot), rf = static_cast<int>(Segment::kRightFoot), hd = static_cast<int>(Segment::kHead);
      if (t > kCaptureAt + 0.5 && t < kHold)
        stature.push_back(std::max(p.p_w_outboard[lf][2], p.p_w_outboard[rf][2]) - p.p_w_outboard[hd][2]);
      if (t < kHold + kTransition + 0.3) {  // settled into the clip
        prev = &p;
        continue;
      }
      const auto est = points_of(p);
      const auto tru = true_points(t), a = true_points(t - 0.005), b = true_points(t + 0.005);
      if (want_feet) {
        char line[512];
        std::snprintf(line, sizeof line, "%s,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%d,%d,%d,%.4f,%.4f\n", res.name.c_str(),
                      t - kHold - kTransition, -est[0].z, -est[1].z, -est[2].z, -est[3].z, -tru[0].z, -tru[1].z, -tru[2].z, -tru[3].z,
                      (p.flags & body_posture_t::FLAG_LEFT_CONTACT) ? 1 : 0, (p.flags & body_posture_t::FLAG_RIGHT_CONTACT) ? 1 : 0,
                      Norm(b[0] - a[0]) / 0.01 < 0.25 || Norm(b[1] - a[1]) / 0.01 < 0.25,
                      Norm(b[2] - a[2]) / 0.01 < 0.25 || Norm(b[3] - a[3]) / 0.01 < 0.25, (p.flags & body_posture_t::FLAG_FLIGHT) ? 1 : 0,
                      -p.p_w_root[2], -hips.At(t).p_W.z);
        feet += line;
      }
      const std::array<Vec3, body::kContactPoints> est_prev = prev ? points_of(*prev) : std::array<Vec3, body::kContactPoints>{};
      const double t_prev = prev ? (prev->utime - kEpoch) * 1e-6 : NAN;
      // A foot in contact, as mocap-demo scores it: its lower contact point (heel or toe) in the
      // truth within 2 cm of the ground (the clip's floor, ClipStanceHeight) and slower than
      // 10 cm/s on each axis; scored at the same point of the estimate.
      for (int k = 0; k < 2; ++k) {
        const int j = -tru[2 * k].z < -tru[2 * k + 1].z ? 2 * k : 2 * k + 1;
        const Vec3 v = (b[j] - a[j]) / 0.01;
        if (-tru[j].z - stance_h > 0.02 || std::hypot(v.x, v.y) > 0.10 || std::fabs(v.z) > 0.10) continue;
        height.push_back(100 * std::fabs(est[j].z - tru[j].z));
        if (t > t_prev) skate.push_back(100 * std::hypot(est[j].x - est_prev[j].x, est[j].y - est_prev[j].y) / (t - t_prev));
      }
      const Vec3 root{p.p_w_root[0], p.p_w_root[1], p.p_w_root[2]};
      if (IsFinite(root)) {
        const double dz = root.z - hips.At(t).p_W.z;
        vz += dz * dz;
        ++nz;
        roots = {roots[1], roots[2], root};
        root_t = {root_t[1], root_t[2], t};
        if (++nroots >= 3) jitter.push_back(100 * Norm(SecondDifference(root_t[0], roots[0], root_t[1], roots[1], root_t[2], roots[2])));
      }
      prev = &p;
    }
    if (want_feet) {
      std::ofstream out(g_feet_csv, std::ios::app);
      out << feet;
      if (!out) throw std::runtime_error(g_feet_csv + ": cannot write");
    }
    res.stature_error_cm = 100 * std::fabs(bench::Percentile(stature, 0.5) - stature_true);
    res.stance_foot_height_p95_cm = bench::Percentile(height, 0.95);
    res.stance_skating_cm_s = bench::Percentile(skate, 0.5);
    res.root_jitter_p99_cm = bench::Percentile(jitter, 0.99);
    res.root_vertical_error_m = nz ? std::sqrt(vz / nz) : NAN;
  }
  res.duration = clips[0]->duration();
  for (int i : worn) {
    res.rmse[i] = std::sqrt(se[i] / n_eval) * 180 / M_PI;
    res.mean_rmse += res.rmse[i];
    res.worst_rmse = std::max(res.worst_rmse, res.rmse[i]);
  }
  res.segments = static_cast<int>(worn.size());
  res.mean_rmse /= worn.size();
  res.joint_cm = 100 * joint_sum / n_eval;
  res.joint_max_cm = 100 * joint_max;
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  std::string json;
  bool arm = false, verbose = false;
  uint64_t seed = 1;
  std::vector<std::string> clips;
  std::string trace;
  uint64_t seed_flag = 1;
  FlagParser flags("mocap-posture-bench",
                   "Simulated wearer per CMU-skeleton clip: 15 sensors with drawn low-cost MEMS errors and random\n"
                   "mountings, each calibrated by the guided procedure, 20 s in the reference pose (captured),\n"
                   "a magnetic disturbance on the legs; fused as mocap-fusiond does. Prints per clip the mean and\n"
                   "worst segment orientation RMSE (deg) and the joint position error (cm). A simulated DGPS\n"
                   "receiver (5 Hz, Doppler velocity 0.05 m/s) on the wearer feeds the velocity aiding as in\n"
                   "mocap-fusiond.");
  flags.SetUsage("mocap-posture-bench [options] CLIP.bvh...");
  flags.AddString("json", 0, &json, "FILE", "write per clip segment_rmse_deg and joint_error_cm");
  flags.AddBool("arm", 0, &arm, "the paper's experiment: three sensors on the right arm");
  flags.AddCustom("seed", 0, "N", "the simulator's seed (default 1)",
                  [&](const std::string& v) { seed_flag = IntegerOrThrow<uint64_t, FlagError>(v, "--seed"); });
  flags.AddBool("verbose", 'v', &verbose, "per-segment RMSE");
  flags.AddString("trace", 0, &trace, "SEGMENT", "one segment's error over time (stderr)");
  flags.AddString("feet-csv", 0, &g_feet_csv, "FILE",
                  "per posture while moving: the heels' and toes' heights (est, true), the contacts (est, true), flight, "
                  "the root's height (est, true), m (tools/plot_feet.py draws it)");
  flags.AddKeyValue("param", 'p', "NAME=VALUE", "an attitude filter parameter (repeatable)",
                    [](const std::string& k, const std::string& v) {
                      try {
                        SetAttitudeParam(&g_attitude, k, v);
                        g_attitude.Validate();
                      } catch (const std::exception& e) {
                        throw FlagError(std::string("--param: ") + e.what());
                      }
                    });
  flags.AddDouble("transition", 0, &kTransition, "the move (and speed-up) from the reference pose into the clip, s");
  bool no_aiding = false;
  flags.AddBool("no-velocity-aiding", 0, &no_aiding, "leave the velocity aiding out");
  flags.AddExit(exit_code::kOk, "every clip ran");
  flags.AddExit(exit_code::kFailure, "a clip failed");
  flags.AddExit(exit_code::kUsage, "bad flags");
  clips = flags.ParseOrExit(argc, argv);
  seed = seed_flag;
  if (no_aiding) g_velocity_aiding = false;
  if (!trace.empty()) {
    const auto seg = SegmentFromName(trace);
    if (!seg) {
      std::fprintf(stderr, "mocap-posture-bench: --trace: unknown segment %s\n", trace.c_str());
      return 2;
    }
    g_trace = static_cast<int>(*seg);
  }
  if (!(kTransition >= 0 && kTransition <= 60)) {
    std::fprintf(stderr, "mocap-posture-bench: --transition: 0..60 s\n");
    return 2;
  }
  if (clips.empty()) {
    std::fprintf(stderr, "mocap-posture-bench: give at least one BVH clip (see --help)\n");
    return 2;
  }
  std::printf("posture accuracy, %s, seed %llu\n", arm ? "three sensors on the right arm (the paper's experiment)"
                                                       : "15 sensors", static_cast<unsigned long long>(seed));
  std::printf("%-14s %8s | %14s %14s | %12s %12s\n", "clip", "dur s", "seg RMSE mean", "seg RMSE max", "joint cm", "joint max cm");
  if (!g_feet_csv.empty())
    std::ofstream(g_feet_csv) << "clip,t,est_l_heel,est_l_toe,est_r_heel,est_r_toe,true_l_heel,true_l_toe,true_r_heel,true_r_toe,"
                                 "est_l_contact,est_r_contact,true_l_contact,true_r_contact,flight,est_root,true_root\n";
  Json js;  // --json: one object per clip that ran
  js.BeginObject().Key("clips").BeginArray();
  int failures = 0;
  io::Progress bar("mocap-posture-bench");
  for (size_t c = 0; c < clips.size(); ++c) {
    try {
      bar.Update(static_cast<double>(c) / static_cast<double>(clips.size()),
                 std::to_string(c + 1) + "/" + std::to_string(clips.size()) + " " + clips[c]);
      const ClipResult r = RunClip(clips[c], arm, seed);
      bar.Break();
      std::printf("%-14s %8.2f | %14.3f %14.3f | %12.3f %12.3f\n", r.name.c_str(), r.duration, r.mean_rmse,
                  r.worst_rmse, r.joint_cm, r.joint_max_cm);
      if (verbose) {
        for (int i = 0; i < body::kSegments; ++i)
          if (r.rmse[i] > 0) std::printf("    %-12s %7.3f deg\n", std::string(SegmentName(static_cast<Segment>(i))).c_str(), r.rmse[i]);
      }
      if (!arm)
        std::printf("%-14s stature error %.2f cm, stance foot height p95 %.2f cm, skating %.2f cm/s, root jitter p99 %.2f cm, "
                    "vertical root RMS %.3f m\n", "", r.stature_error_cm, r.stance_foot_height_p95_cm, r.stance_skating_cm_s,
                    r.root_jitter_p99_cm, r.root_vertical_error_m);
      js.BeginObject().Key("clip").String(r.name).Key("segment_rmse_deg").Number(r.mean_rmse, 4).Key("joint_error_cm").Number(r.joint_cm, 4);
      if (!arm)
        js.Key("stature_error_cm").Number(r.stature_error_cm, 3).Key("stance_foot_height_p95_cm").Number(r.stance_foot_height_p95_cm, 3)
            .Key("stance_skating_cm_s").Number(r.stance_skating_cm_s, 3).Key("root_jitter_p99_cm").Number(r.root_jitter_p99_cm, 3)
            .Key("root_vertical_error_m").Number(r.root_vertical_error_m, 4);
      js.EndObject();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mocap-posture-bench: %s: %s\n", clips[c].c_str(), e.what());
      ++failures;
    }
  }
  js.EndArray().EndObject();
  if (!json.empty()) std::ofstream(json) << js.str();
  return failures ? 1 : 0;
}
