// mocap-demo: the end-to-end demo. N simulated wearers (walking and running on circles through a
// site, each with 15 simulated sensors and a simulated DGPS receiver) run as real processes over
// real LCM multicast (in a private network namespace unless --no-isolate), supervised as
// mocap-launch does; mocap-record records everything; afterwards the log is scored against the
// simulated wearers' ground truth and rendered.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <deque>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <mutex>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "field_demo.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/command_ack_t.hpp"
#include "mocap/link/auth.h"
#include "mocap/common/number.h"
#include "mocap/common/stats.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/flags.h"
#include "mocap/common/json.h"
#include "mocap/body/body_model.h"
#include "mocap/io/progress.h"
#include "mocap/io/clock.h"
#include "mocap/io/data_dir.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/line_reader.h"
#include "mocap/ops/site_config.h"
#include "mocap/ops/supervisor.h"
#include "mocap/simulation/simulated_wearer.h"
#include "mocap/sensor_health_t.hpp"
#include "mocap/wearer_health_t.hpp"

using namespace mocap;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

constexpr double kStand = 4, kTransition = 2, kCaptureAt = 3;  // s on each wearer's script

struct DemoWearer {
  std::string name, gait;
  simulation::WearerScript script;
  std::unique_ptr<simulation::SimulatedWearer> sim;
};

std::string WearerName(int i) {
  static const char* names[] = {"ann", "bob", "cat", "dan", "eve", "fay", "gus", "hal", "ivy", "jon", "kim", "lou"};
  return i < 12 ? names[i] : "w" + std::to_string(i + 1);
}

// The site: wearer i walks (even i) or runs (odd i) a circle; starts spread over the field.
std::string SiteText(const std::vector<DemoWearer>& ws, double gait_seconds) {
  std::ostringstream o;
  o.precision(10);
  o << "# Written by mocap-demo: the demo's site (run it again with mocap-launch -c this file).\n"
    << "site.name = demo-field\nsite.origin = 52.0 4.37 0\nsite.declination = 2.0\n"
    << "lcm_url = udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304\nfusion.rate_hz = 100\nlogger.enable = true\nlogger.file = demo.lcmlog\n";
  for (size_t i = 0; i < ws.size(); ++i) {
    const auto& w = ws[i];
    const std::string p = "wearer." + w.name + ".";
    o << "\n" << p << "sensors = all\n"
      << p << "sim.gait = " << w.gait << "\n"
      << p << "sim.start = " << w.script.start_W.x << " " << w.script.start_W.y << " 0\n"
      << p << "sim.heading = " << w.script.heading * 180 / M_PI << "\n"
      << p << "sim.turn_radius = " << w.script.turn_radius << "\n"
      << p << "sim.stand = " << w.script.stand_s << "\n"
      << p << "sim.transition = " << w.script.transition_s << "\n"
      << p << "sim.gait_seconds = " << gait_seconds << "\n"
      << p << "positioning.source = sim\n"
      << p << "positioning.sim.profile = dgps\n"
      << p << "positioning.sim.seed = " << i + 1 << "\n";
    // The body measured from the clip's skeleton, as a user would measure their wearer.
    const auto& d = w.sim->fit().dims;
    for (int s = 0; s < kNumSegments; ++s)
      o << p << "length." << SegmentName(static_cast<Segment>(s)) << " = " << d.length[s] << "\n";
    o << p << "hip_half_width = " << d.hip_half_width << "\n"
      << p << "shoulder_half_width = " << d.shoulder_half_width << "\n"
      << p << "foot_drop = " << d.foot_drop << "\n"
      << p << "hip_drop = " << d.hip_drop << "\n";
  }
  return o.str();
}



struct WearerScore {
  std::string name, gait;
  long postures = 0, scored = 0;
  std::array<double, kNumSegments> se{};
  double joint_sum = 0, root_sum = 0;
  long root_n = 0;
  int64_t received = 0, lost = 0;
  // What a user sees (issue 14's scores, truth from the simulator).
  std::vector<double> stature_est_m;       // standing, after the capture: head top over the lower toe
  double stature_true_m = NAN;             // the clip's, standing
  std::vector<double> stance_height_cm;    // |est - true height| of a standing foot's contact point
  std::vector<double> stance_speed_cm_s;   // est horizontal speed of a standing foot's contact point
  std::vector<double> root_jitter_cm;      // |second difference| of the root per posture (uneven instants allowed), moving
  double root_z_se = 0;
  long root_z_n = 0;
  // The previous postures' est contact points and roots (for speeds and second differences).
  struct Past {
    double t;
    std::array<Vec3, body::kContactPoints> p;
    std::array<bool, body::kContactPoints> planted;
  };
  std::deque<Past> history;  // the last postures' est contact points, and which stood in the truth
  double last_t = NAN;
  std::array<Vec3, 3> roots{};  // the last three roots, newest last
  std::array<double, 3> root_t{};  // their instants, s
  long roots_n = 0;
  double StatureErrorCm() const { return 100 * std::fabs(Percentile(stature_est_m, 0.5) - stature_true_m); }
  double StanceHeightP95Cm() const { return Percentile(stance_height_cm, 0.95); }
  double SkatingCmS() const { return Percentile(stance_speed_cm_s, 0.5); }
  double RootJitterP99Cm() const { return Percentile(root_jitter_cm, 0.99); }
  double RootVerticalErrorM() const { return root_z_n ? std::sqrt(root_z_se / root_z_n) : NAN; }
  double SegmentRmse() const {
    double m = 0;
    for (double s : se) m += std::sqrt(s / std::max(1L, scored)) * 180 / M_PI;
    return m / kNumSegments;
  }
};

// The demo's wearers: i walks (even i) or runs (odd i) a circle; starts spread over the field.
std::vector<DemoWearer> BuildWearers(int n_wearers, double duration) {
  std::vector<DemoWearer> ws(static_cast<size_t>(n_wearers));
  const std::string data = io::DataDir();
  std::map<std::string, sensor::BvhClip> clips;
  for (int i = 0; i < n_wearers; ++i) {
    DemoWearer& w = ws[i];
    w.name = WearerName(i);
    w.gait = i % 2 == 0 ? "walk" : "run";
    const double ring = 6.0 * (i / 2);
    w.script.start_W = {ring * std::cos(1.3 * i), ring * std::sin(1.3 * i) + 3.0 * (i % 2), 0};
    w.script.heading = std::fmod(47.0 * i, 360.0) * M_PI / 180;
    w.script.turn_radius = (i % 2 == 0 ? 5.0 + 0.5 * i : 11.0 + 0.5 * i) * (i % 4 < 2 ? 1 : -1);
    w.script.stand_s = kStand;
    w.script.transition_s = kTransition;
    w.script.gait_s = duration + 5;
    simulation::WearerSimSpec spec;
    spec.gait = w.gait;
    if (!clips.count(w.gait)) clips[w.gait] = sensor::ParseBvh(io::ReadFile(spec.ClipFile(data)));
    w.sim = std::make_unique<simulation::SimulatedWearer>(clips[w.gait], w.script, spec.CycleMin(), spec.CycleMax());
  }
  return ws;
}

/// Scores the postures of a log against the wearers' ground truth: each segment at the posture's
/// instant (utime - segment_age_us: a late segment at its own sample), while moving; the latency of
/// every posture after the capture.
/// Returns false when the log is damaged (scored up to the damage, which is named on stderr).
bool ScoreLog(const std::string& log_path, const std::vector<DemoWearer>& ws, int64_t epoch,
              std::map<std::string, WearerScore>* score, std::vector<double>* latency_ms, const std::string& key_file = "") {
  // A field site's base: only postures with the site key's valid MAC are the wearers'.
  std::unique_ptr<link::Verifier> verifier;
  if (!key_file.empty()) verifier = std::make_unique<link::Verifier>(link::ParseSiteKey(io::ReadSecretFile(key_file)));
  std::map<std::string, const DemoWearer*> by_name;
  std::map<std::string, body::BodyModel> bodies;  // each wearer's, for the joint error
  for (const auto& w : ws) {
    by_name[w.name] = &w;
    (*score)[w.name].name = w.name;
    (*score)[w.name].gait = w.gait;
    bodies.emplace(w.name, body::BodyModel(w.sim->fit().dims));
    (*score)[w.name].stature_true_m = w.sim->clip_stature();
  }
  io::LcmLogReader log(log_path);
  io::LogEvent ev;
  while (log.Next(&ev)) {
    const std::string& ch = ev.channel;
    if (ch.size() <= 8 || ch.compare(ch.size() - 8, 8, "/POSTURE") != 0) continue;
    body_posture_t p;
    size_t n = ev.data.size();
    if (verifier && verifier->Verify(ch, ev.data.data(), ev.data.size(), &n) != link::Verdict::kValid) continue;
    if (!DecodeLcm(&p, ev.data.data(), n) || !by_name.count(p.wearer)) continue;
    const DemoWearer& w = *by_name[p.wearer];
    WearerScore& s = (*score)[p.wearer];
    ++s.postures;
    const double t = (p.utime - epoch) * 1e-6;
    if (t < kCaptureAt + 0.5) continue;  // before the reference pose was captured
    latency_ms->push_back((p.publish_utime - p.utime) * 1e-3);
    {
      // What a user sees. NED: height = -z. The est toes are the foot segments' outboard ends.
      const int lf = static_cast<int>(Segment::kLeftFoot), rf = static_cast<int>(Segment::kRightFoot);
      const int hd = static_cast<int>(Segment::kHead);
      const std::array<Vec3, 2> toe = {Vec3{p.p_w_outboard[lf][0], p.p_w_outboard[lf][1], p.p_w_outboard[lf][2]},
                                       Vec3{p.p_w_outboard[rf][0], p.p_w_outboard[rf][1], p.p_w_outboard[rf][2]}};
      if (t < kStand) s.stature_est_m.push_back(std::max(toe[0].z, toe[1].z) - p.p_w_outboard[hd][2]);
      const Vec3 root{p.p_w_root[0], p.p_w_root[1], p.p_w_root[2]};
      if (t >= w.sim->gait_start()) {
        // A foot in contact: its lowest contact point (heel or toe, body::ContactPoints) in the
        // simulator's truth within 2 cm of the ground and moving at under 10 cm/s; scored at the
        // same point of the estimate (its height, and its horizontal speed over 30 ms).
        const body::BodyModel& body = bodies.at(p.wearer);
        auto true_points = [&](double tt) {
          const body::SegmentArray q = w.sim->Truth(tt);
          return body::ContactPoints(body, q, body.Forward(q, w.sim->Root(tt)));
        };
        const auto tp = true_points(t), tm = true_points(t - 0.005), tn = true_points(t + 0.005);
        body::SegmentArray q_est;
        for (int i = 0; i < kNumSegments; ++i) q_est[i] = Normalized(Quat{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]});
        const auto ep = body::ContactPoints(body, q_est, body.Forward(q_est, IsFinite(root) ? root : Vec3{0, 0, 0}));
        std::array<bool, body::kContactPoints> planted{};
        for (int k = 0; k < 2; ++k) {
          const int c = -tp[2 * k].z < -tp[2 * k + 1].z ? 2 * k : 2 * k + 1;
          const Vec3 v = (tn[c] - tm[c]) / 0.01;
          if (-tp[c].z > 0.02 || std::hypot(v.x, v.y) > 0.10 || std::fabs(v.z) > 0.10) continue;  // not standing
          if (!IsFinite(root)) continue;
          s.stance_height_cm.push_back(100 * std::fabs(ep[c].z - tp[c].z));
          // The speed over the last 30 ms or more (postures come at uneven instants, a few ms
          // apart at times: a tenth of a millimetre over 3 ms would read as 3 cm/s), the point
          // standing at both ends.
          for (auto it = s.history.rbegin(); it != s.history.rend(); ++it)
            if (t - it->t >= 0.03) {
              if (it->planted[c] && t - it->t < 0.06)
                s.stance_speed_cm_s.push_back(100 * std::hypot(ep[c].x - it->p[c].x, ep[c].y - it->p[c].y) / (t - it->t));
              break;
            }
          planted[c] = true;
        }
        s.history.push_back({t, ep, planted});
        while (s.history.size() > 16) s.history.pop_front();
        if (IsFinite(root)) {
          const Vec3 r = w.sim->Root(t);
          s.root_z_se += (root.z - r.z) * (root.z - r.z);
          ++s.root_z_n;
          s.roots = {s.roots[1], s.roots[2], root};
          s.root_t = {s.root_t[1], s.root_t[2], t};
          if (++s.roots_n >= 3)
            s.root_jitter_cm.push_back(100 * Norm(SecondDifference(s.root_t[0], s.roots[0], s.root_t[1], s.roots[1], s.root_t[2], s.roots[2])));
        }
      }
      s.last_t = t;
    }
    if (t < w.sim->gait_start()) continue;  // scored while moving
    body::SegmentArray truth, est;
    for (int i = 0; i < kNumSegments; ++i) {
      const double ti = (p.utime - p.segment_age_us[i] - epoch) * 1e-6;  // the instant (late segments: their sample)
      truth[i] = w.sim->Truth(ti)[i];
      est[i] = Normalized(Quat{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]});
      const double e = AngleBetween(est[i], truth[i]);
      s.se[i] += e * e;
    }
    const body::BodyModel& body = bodies.at(p.wearer);
    const auto je = body.Forward(est, {0, 0, 0}), jt = body.Forward(truth, {0, 0, 0});
    double js = 0;
    for (int i = 0; i < kNumSegments; ++i) js += Norm(je.outboard[i] - jt.outboard[i]);
    s.joint_sum += js / kNumSegments;
    ++s.scored;
    if (std::isfinite(p.p_w_root[0])) {
      const Vec3 r = w.sim->Root(t);
      s.root_sum += std::hypot(p.p_w_root[0] - r.x, p.p_w_root[1] - r.y);
      ++s.root_n;
    }
  }
  if (log.damaged()) std::fprintf(stderr, "mocap-demo: %s; scored the postures before it\n", log.damage().c_str());
  return !log.damaged();
}

/// A wearer's accuracy members in a JSON object: segment RMSE, joint and root error.
void WearerScoreFields(const WearerScore& s, Json* j) {
  j->Key("segment_rmse_deg").Number(s.SegmentRmse(), 4).Key("joint_error_cm").Number(100 * s.joint_sum / std::max(1L, s.scored), 4);
  j->Key("root_error_m").Number(s.root_n ? s.root_sum / s.root_n : NAN, 4);
}

void PrintScores(const std::vector<DemoWearer>& ws, const std::map<std::string, WearerScore>& score) {
  std::printf("   %-6s %-5s %7s %10s %10s %9s\n", "wearer", "gait", "m/s", "seg. deg", "joint cm", "root m");
  double rmse = 0, joint = 0, root = 0;
  int root_n = 0;
  for (const auto& w : ws) {
    const WearerScore& s = score.at(w.name);
    const double j = 100 * s.joint_sum / std::max(1L, s.scored), r = s.root_n ? s.root_sum / s.root_n : NAN;
    std::printf("   %-6s %-5s %7.2f %10.2f %10.2f %9.2f\n", s.name.c_str(), s.gait.c_str(), w.sim->speed(), s.SegmentRmse(), j, r);
    rmse += s.SegmentRmse() / ws.size();
    joint += j / ws.size();
    if (s.root_n) root += r, ++root_n;
  }
  std::printf("   mean: segment RMSE %.2f deg, joint error %.2f cm, root %.2f m (while moving)\n", rmse, joint,
              root_n ? root / root_n : NAN);
  std::printf("   %-6s %11s %16s %15s %15s %14s\n", "wearer", "stature cm", "stance foot cm", "skating cm/s",
              "root jitter cm", "root vert. m");
  for (const auto& w : ws) {
    const WearerScore& s = score.at(w.name);
    std::printf("   %-6s %11.2f %16.2f %15.2f %15.2f %14.2f\n", s.name.c_str(), s.StatureErrorCm(), s.StanceHeightP95Cm(),
                s.SkatingCmS(), s.RootJitterP99Cm(), s.RootVerticalErrorM());
  }
  std::printf("   (stature error; stance foot height p95; skating median; root jitter p99; vertical root RMS)\n");
}

/// --score: the demo's wearers (from DIR/summary.json: wearers, duration_s, epoch_utime) against
/// another log's postures.
int ScoreOnly(const std::string& log_path, const std::string& out) {
  std::string summary;
  try {
    summary = io::ReadFile(out + "/summary.json");
  } catch (const std::exception& e) {
    std::cerr << "mocap-demo: --score needs the demo's summary: " << e.what() << "\n";
    return 2;
  }
  auto field = [&](const char* key) {
    const std::string k = std::string("\"") + key + "\": ";
    const size_t at = summary.find(k);
    if (at == std::string::npos) throw std::runtime_error(out + "/summary.json has no " + key);
    const size_t from = at + k.size(), to = summary.find_first_of(",}\n", from);
    double v = 0;
    if (!ParseNumber(std::string_view(summary).substr(from, to == std::string::npos ? std::string::npos : to - from), &v))
      throw std::runtime_error(out + "/summary.json: " + key + " is not a number");
    return v;
  };
  try {
    const int n = static_cast<int>(field("wearers"));
    const double duration = field("duration_s");
    const auto epoch = static_cast<int64_t>(field("epoch_utime"));
    const std::vector<DemoWearer> ws = BuildWearers(n, duration);
    std::map<std::string, WearerScore> score;
    std::vector<double> latency_ms;
    const bool intact = ScoreLog(log_path, ws, epoch, &score, &latency_ms);
    std::printf("== %s against the ground truth of %s\n", log_path.c_str(), out.c_str());
    PrintScores(ws, score);
    Json j;
    j.BeginObject().Key("log").String(log_path).Key("per_wearer").BeginArray();
    for (const auto& w : ws) {
      const WearerScore& s = score[w.name];
      j.BeginObject().Key("name").String(s.name).Key("postures").Integer(s.postures);
      WearerScoreFields(s, &j);
      j.EndObject();
    }
    j.EndArray().EndObject();
    std::ofstream(out + "/score.json") << j.str();
    if (!intact) return 3;
  } catch (const std::exception& e) {
    std::cerr << "mocap-demo: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int n_wearers = 3;
  double duration = 20;
  std::string out = "demo_out", bin_dir = ops::SelfDir();
  std::string score_log;
  bool no_isolate = false, no_render = false, field = false, no_restart = false, no_intruder = false;
  double loss = 0.1, outage = 0;
  FlagParser flags("mocap-demo",
                   "The end-to-end demo: N simulated wearers (walking and running on circles through an\n"
                   "outdoor site; 15 simulated sensors each with drawn low-cost MEMS errors and a random\n"
                   "mounting, a simulated DGPS receiver) run as real processes -- mocap-sensord, mocap-positiond,\n"
                   "mocap-fusiond, mocap-record -- over real LCM multicast inside a private network namespace.\n"
                   "Each wearer stands in the reference pose (captured by a command after 3 s), then walks or\n"
                   "runs. Afterwards the log is scored against the simulators' ground truth and rendered.\n"
                   "Writes DIR/demo.mp4, DIR/demo.png, DIR/demo_map.png, DIR/summary.json, DIR/demo.lcmlog,\n"
                   "DIR/site.conf (the site, for mocap-launch) and DIR/logs/. Needs root for the namespace.");
  flags.AddExit(exit_code::kOk, "done and every process ended cleanly");
  flags.AddExit(exit_code::kFailure, "a process failed, nothing was received, or (without --score) the recorded log is damaged");
  flags.AddExit(exit_code::kUsage, "bad flags");
  flags.AddExit(exit_code::kDamagedInput, "--score: the log is damaged (scored up to the damage)");
  flags.AddInt("wearers", 'n', &n_wearers, "number of wearers, 1..50 (default 3)");
  flags.AddDouble("duration", 'd', &duration, "seconds of tracking, 8..3600 (default 20)");
  flags.AddString("out", 'o', &out, "DIR", "output folder (default demo_out)");
  flags.AddBool("no-isolate", 0, &no_isolate, "run on the host network (a real LAN) instead of a private namespace");
  flags.AddBool("no-render", 0, &no_render, "skip the MP4/PNG rendering");
  flags.AddBool("field", 0, &field,
                "a field site: each wearer's body computer in a network namespace of its own (mocap-launch --role\n"
                "body: its daemons, a local recording in DIR/bodies/<wearer>/, mocap-bridge), the base in another\n"
                "(mocap-launch --role base, mosquitto with TLS, a credential per body computer and the ACL), joined\n"
                "by veth pairs through a bridge with --loss on every body's link; LCM authentication on; the broker\n"
                "restarts half-way; an intruder namespace tries spoofed LCM messages and the broker. summary.json\n"
                "gains \"field\" (link figures, recovery, every intrusion attempt and whether it was refused)");
  flags.AddDouble("loss", 0, &loss, "--field: the fraction of each body's radio packets lost, each way, 0..0.5 (default 0.1)");
  flags.AddBool("no-broker-restart", 0, &no_restart, "--field: keep the broker up");
  flags.AddDouble("outage", 0, &outage,
                  "--field: the last wearer's radio link silent (every packet lost) for this many seconds, from 6 s\n"
                  "after the start; the broker restart then comes 3 s after it; --duration must leave 12 s after it\n"
                  "(default 0: none)");
  flags.AddBool("no-intruder", 0, &no_intruder, "--field: no intrusion attempts");
  flags.AddString("bin-dir", 0, &bin_dir, "DIR", "where the mocap executables are (default: beside mocap-demo)");
  flags.AddString("score", 0, &score_log, "LOG",
                  "run nothing: score the postures of LOG (e.g. mocap-replay's postures.lcmlog of DIR/demo.lcmlog)\n"
                  "against the ground truth of the demo in --out DIR (its summary.json); writes DIR/score.json");
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (!pos.empty()) throw FlagError("unexpected argument '" + pos[0] + "'");
    if (n_wearers < 1 || n_wearers > 50) throw FlagError("--wearers: want 1..50");
    if (!(duration >= 8 && duration <= 3600)) throw FlagError("--duration: want 8..3600 s");
    if (!(loss >= 0 && loss <= 0.5)) throw FlagError("--loss: want 0..0.5");
    if (!(outage >= 0 && outage <= 600)) throw FlagError("--outage: want 0..600 s");
    if (outage > 0 && duration < kStand + 2 + outage + 12) throw FlagError("--outage: --duration must be at least the outage + 18 s");
    if (field && no_isolate) throw FlagError("--field builds its own network in a private namespace: not with --no-isolate");
  } catch (const std::exception& e) {
    std::cerr << "mocap-demo: " << e.what() << "\n";
    return 2;
  }
  if (!score_log.empty()) return ScoreOnly(score_log, out);
  if (!no_isolate) {
    std::string why;
    if (!ops::IsolateNetwork(&why)) {
      std::cerr << "mocap-demo: cannot make a private network namespace (" << why
                << "); run as root (scripts/setup.sh's machine is), or pass --no-isolate to use the host network\n";
      return 1;
    }
  }
  mkdir(out.c_str(), 0755);
  mkdir((out + "/logs").c_str(), 0755);
  const std::string log_path = out + "/demo.lcmlog";
  unlink(log_path.c_str());

  // The wearers (the same simulated people the daemons will build from the site file).
  const std::vector<DemoWearer> ws = BuildWearers(n_wearers, duration);
  // --field: the network, the credentials, the broker; from here this process is the base's.
  std::unique_ptr<demo::FieldDemo> fd;
  if (field) {
    demo::FieldDemo::Options fo;
    fo.out = out;
    fo.bin_dir = bin_dir;
    for (const auto& w : ws) fo.wearers.push_back(w.name);
    fo.loss = loss;
    fo.intrude_at_s = no_intruder ? 0 : kStand + 1;
    // (with an outage: the outage after the intruder, the restart after the outage)
    fo.outage_s = outage;
    fo.outage_at_s = kStand + 2;
    fo.restart_at_s = no_restart ? 0 : outage > 0 ? fo.outage_at_s + outage + 3 : std::max(kStand + 3.5, duration / 2);
    try {
      std::printf("== mocap-demo --field: a network namespace per body computer, the base's, an intruder's; CA, credentials, broker\n");
      std::fflush(stdout);
      fd = std::make_unique<demo::FieldDemo>(fo);
    } catch (const std::exception& e) {
      std::cerr << "mocap-demo: --field: " << e.what() << "\n";
      return 1;
    }
  }
  // s for the processes to start before the wearers' t = 0 (a field site checks each body's plan first)
  // (field: 16 processes per body computer; under the sanitizers 3 bodies took longer than 7.5 s
  // to publish every sensor's samples)
  const double startup = field ? 8 + 1.0 * n_wearers : 2.5 + 0.05 * n_wearers;
  const int64_t epoch = io::NowUtime() + static_cast<int64_t>(startup * 1e6);
  const std::string site_file = out + "/site.conf";
  {
    std::ofstream f(site_file);
    f << SiteText(ws, duration + 5);
    if (fd) f << fd->SiteKeys(epoch);
  }
  std::vector<ops::ProcessSpec> plan;
  if (fd) plan = fd->Plan(site_file, startup + duration);
  else try {
    const ops::SiteConfig site = ops::ParseSiteConfig(io::ReadFile(site_file), site_file);
    ops::PlanOptions po;
    po.bin_dir = bin_dir;
    po.out_dir = out;
    po.sim_epoch_utime = epoch;
    plan = ops::Plan(site, po);
  } catch (const std::exception& e) {
    std::cerr << "mocap-demo: " << e.what() << "\n";
    return 1;
  }
  std::printf("== mocap-demo: %d wearers x 15 sensors + DGPS + fusion for %.0f s, %zu processes, %s\n", n_wearers,
              duration, plan.size(),
              field ? "field site (a body computer per wearer, MQTT over lossy links)"
                    : no_isolate ? "host network" : "private network namespace (loopback multicast)");
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);

  lcm::LCM lcm("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304");
  if (!lcm.good()) {
    std::cerr << "mocap-demo: cannot open LCM\n";
    return 1;
  }
  // The counters come to us directly (a queue long enough for every sensor's final report, which
  // all arrive together when the daemons stop), not from the log.
  std::mutex mu;
  std::map<std::string, int64_t> published;                      // sensor channel -> samples published
  std::map<std::string, std::pair<int64_t, int64_t>> fusion_rx;  // wearer -> received, sequence gaps
  std::map<std::string, int64_t> root_replacements;               // wearer -> the body root placed again
  struct Rx {
    std::mutex* mu;
    std::map<std::string, int64_t>* published;
    std::map<std::string, std::pair<int64_t, int64_t>>* fusion_rx;
    std::map<std::string, int64_t>* replacements;
    void Handle(const lcm::ReceiveBuffer* rb, const std::string& ch) {
      std::lock_guard<std::mutex> l(*mu);
      channels::SegmentChannel sc;
      if (channels::ParseSegmentChannel(ch, &sc, "")) {
        sensor_health_t h;
        if (DecodeLcm(&h, rb->data, rb->data_size)) (*published)[ch] = h.samples_published;
      } else {
        wearer_health_t h;
        if (DecodeLcm(&h, rb->data, rb->data_size)) {
          (*fusion_rx)[h.wearer] = {h.samples_received, h.samples_lost};
          (*replacements)[h.wearer] = h.root_replacements;
        }
      }
    }
  } rx{&mu, &published, &fusion_rx, &root_replacements};
  lcm.subscribe("MOCAP/.*/HEALTH", &Rx::Handle, &rx)->setQueueCapacity(100000);
  // The node status channels heard: the sources start once fusion and the recorder listen
  // (ProcessSpec::start_after_heard), handed to the supervisor on its tick.
  struct NodeRx {
    std::mutex* mu;
    std::set<std::string> heard;
    void Handle(const lcm::ReceiveBuffer*, const std::string& ch) {
      std::lock_guard<std::mutex> l(*mu);
      heard.insert(ch);
    }
  } node_rx{&mu, {}};
  lcm.subscribe("MOCAP/NODE/.*", &NodeRx::Handle, &node_rx);
  // The capture's answers (every mode) and, with --field, the postures arriving at the base
  // (recovery after the broker's restart).
  struct FieldRx {
    std::mutex* mu;
    demo::FieldDemo* fd;
    std::set<std::string> acked;
    void Posture(const lcm::ReceiveBuffer*, const std::string& ch) {
      if (ch.size() > 14) fd->PostureAtBase(ch.substr(6, ch.size() - 14));
    }
    // Done only when fusiond captured: it refuses while the wearer moves or while a sensor of
    // wearer.<name>.segments (set by the plan from the site) is not yet publishing (a slow body
    // computer still starting them: seen under the sanitizers, such segments had stayed
    // unaligned, 100+ deg off), and the capture is sent again.
    void Ack(const lcm::ReceiveBuffer* rb, const std::string&) {
      command_ack_t a;
      if (!DecodeLcm(&a, rb->data, rb->data_size) || a.command_id != 1 || a.node.rfind("fusiond", 0) != 0 || !a.ok) return;
      std::lock_guard<std::mutex> l(*mu);
      acked.insert(a.wearer);
    }
  } field_rx{&mu, fd.get(), {}};
  link::MessageAuth auth;
  lcm.subscribe(channels::CommandAck(""), &FieldRx::Ack, &field_rx);
  if (fd) {
    lcm.subscribe("MOCAP/[^/]+/POSTURE", &FieldRx::Posture, &field_rx);
    auth = link::MessageAuth(link::ParseSiteKey(io::ReadSecretFile(fd->site_key_file())), "demo/base",
                             static_cast<uint64_t>(io::NowUtime()));
  }
  ops::Supervisor* sup_ptr = nullptr;
  std::atomic<bool> rx_done{false};
  std::thread rx_thread([&] {
    while (!rx_done) lcm.handleTimeout(50);
  });
  bool captured = false;
  double last_capture = -1;
  ops::SupervisorOptions so;
  so.echo = false;
  so.log_dir = out + "/logs";
  so.status_period_s = 0;
  so.duration_s = startup + duration + (fd ? 5 : 0);  // (field: the base outlives the bodies by 3 s)
  io::Progress bar("   mocap-demo", true, stdout);
  so.tick = [&](double t) {
    if (sup_ptr) {
      std::set<std::string> heard;
      {
        std::lock_guard<std::mutex> l(mu);
        heard = node_rx.heard;
      }
      for (const auto& ch : heard) sup_ptr->Heard(ch);
    }
    const double since_epoch = (io::NowUtime() - epoch) * 1e-6;
    // Every wearer stands in the reference pose facing its start heading: capture (Eq. 26). Sent
    // again, while it still stands, to a wearer whose fusion has not captured every segment (in
    // the field the command crosses a lossy broker; on a loaded machine a sensor may not publish
    // yet).
    const bool again = captured && since_epoch < kStand - 0.3 && since_epoch - last_capture >= 0.25;
    if ((!captured && since_epoch >= kCaptureAt) || again) {
      std::set<std::string> acked;
      {
        std::lock_guard<std::mutex> l(mu);
        acked = field_rx.acked;
      }
      for (const auto& w : ws) {
        if (acked.count(w.name)) continue;
        command_t c;
        c.utime = io::NowUtime();
        c.command_id = 1;
        c.wearer = w.name;
        c.command = command_t::CMD_CAPTURE_REFERENCE_POSE;
        c.argument = std::to_string(w.script.heading * 180 / M_PI);
        const std::string bytes = auth.Encode(channels::Command(""), c);
        lcm.publish(channels::Command(""), bytes.data(), static_cast<unsigned>(bytes.size()));
      }
      captured = true;
      last_capture = since_epoch;
    }
    if (fd) fd->Tick(since_epoch);
    const char* phase = since_epoch < 0 ? "starting" : since_epoch < kCaptureAt ? "standing" : since_epoch < kStand ? "captured" : "moving";
    bar.Update(std::min(1.0, t / (startup + duration)), phase);  // (the bar redraws at most 5 times a second)
  };
  int rc_run;
  std::vector<ops::ProcessStatus> status;
  try {
    ops::Supervisor sup(plan, so);
    sup_ptr = &sup;
    rc_run = sup.Run(g_stop);
    status = sup.status();
  } catch (const std::exception& e) {
    std::cerr << "\nmocap-demo: " << e.what() << "\n";
    rx_done = true;
    rx_thread.join();
    return 1;
  }
  usleep(300000);  // the last reports in flight
  rx_done = true;
  rx_thread.join();
  bar.Finish();
  int restarts = 0;
  for (const auto& s : status) restarts += s.restarts;
  if (rc_run != 0) {
    std::printf("   not every process ended cleanly (see %s/logs/launch.log):\n%s", out.c_str(),
                ops::Supervisor::FormatTable(status).c_str());
  }

  // Score the log.
  std::map<std::string, WearerScore> score;
  std::vector<double> latency_ms;
  bool log_intact = true;
  try {
    log_intact = ScoreLog(log_path, ws, epoch, &score, &latency_ms, fd ? fd->site_key_file() : "");
  } catch (const std::exception& e) {
    std::cerr << "mocap-demo: " << e.what() << "\n";
    return 1;
  }
  int64_t field_published = -1;
  if (fd) {
    // What the bodies published, as they recorded it; what the base received.
    fusion_rx.clear();
    fd->Analyze(log_path, &field_published, &fusion_rx);
  }
  for (const auto& [name, r] : fusion_rx)
    if (score.count(name)) score[name].received = r.first, score[name].lost = r.second;
  int64_t n_pub = 0, n_recv = 0, n_gaps = 0;
  for (const auto& [ch, n] : published) n_pub += n;
  if (field_published >= 0) n_pub = field_published;
  double rmse = 0, joint = 0, root = 0;
  long scored = 0, postures = 0;
  int root_wearers = 0;
  for (const auto& [name, s] : score) {
    n_recv += s.received;
    n_gaps += s.lost;
    postures += s.postures;
    scored += s.scored;
    rmse += s.SegmentRmse() / score.size();
    joint += 100 * s.joint_sum / std::max(1L, s.scored) / score.size();
    if (s.root_n) {
      root += s.root_sum / s.root_n;
      ++root_wearers;
    }
  }
  if (root_wearers) root /= root_wearers;
  const double p50 = Percentile(latency_ms, 0.5), p99 = Percentile(latency_ms, 0.99);

  // Pictures.
  int rc_render = 0;
  if (!no_render && postures > 0) {
    std::printf("== rendering %s\n", log_path.c_str());
    // (--png-at counts from the first posture: a field site's bodies check their plans first and
    // post their first postures a few seconds into the start-up, and stop at its end)
    const std::string at = std::to_string(std::max(1.0, fd ? duration - 2 : startup + duration - 3 - 1));
    // The video: the whole site from above (every wearer stays in view); the picture: behind the
    // first wearer, close enough to see the posture; the map: the last frame from above.
    std::vector<std::string> key;
    if (fd) key = {"--key", fd->site_key_file()};  // the base draws only what is signed
    auto render = [&](std::vector<std::string> a) {
      a.insert(a.end(), key.begin(), key.end());
      return ops::RunForeground(a);
    };
    rc_render |= render({bin_dir + "/mocap-render", "-i", log_path, "--mp4", out + "/demo.mp4", "--view", "map"});
    rc_render |= render({bin_dir + "/mocap-render", "-i", log_path, "--png", out + "/demo.png", "--png-at", at, "--view", "follow"});
    rc_render |= render({bin_dir + "/mocap-render", "-i", log_path, "--png", out + "/demo_map.png", "--view", "map"});
  }

  // The means of what a user sees, over the wearers that have them.
  auto mean_of = [&](double (WearerScore::*f)() const) {
    double sum = 0;
    int n = 0;
    for (const auto& w : ws) {
      const double v = (score[w.name].*f)();
      if (std::isfinite(v)) sum += v, ++n;
    }
    return n ? sum / n : NAN;
  };
  Json js;
  js.BeginObject().Key("wearers").Integer(n_wearers).Key("duration_s").Number(duration, 3).Key("epoch_utime").Integer(epoch);
  js.Key("isolated").Bool(!no_isolate).Key("samples_published").Integer(n_pub).Key("samples_received").Integer(n_recv);
  js.Key("messages_lost").Integer(std::max<int64_t>(0, n_pub - n_recv)).Key("sequence_gaps").Integer(n_gaps);
  js.Key("postures").Integer(postures).Key("postures_scored").Integer(scored);
  js.Key("latency_p50_ms").Number(p50, 3).Key("latency_p99_ms").Number(p99, 3);
  js.Key("segment_rmse_deg").Number(rmse, 4).Key("joint_error_cm").Number(joint, 4).Key("root_error_m").Number(root, 4);
  js.Key("stature_error_cm").Number(mean_of(&WearerScore::StatureErrorCm), 4);
  js.Key("stance_foot_height_p95_cm").Number(mean_of(&WearerScore::StanceHeightP95Cm), 4);
  js.Key("stance_skating_cm_s").Number(mean_of(&WearerScore::SkatingCmS), 4);
  js.Key("root_jitter_p99_cm").Number(mean_of(&WearerScore::RootJitterP99Cm), 4);
  js.Key("root_vertical_error_m").Number(mean_of(&WearerScore::RootVerticalErrorM), 4);
  js.Key("processes").Integer(static_cast<int64_t>(status.size())).Key("restarts").Integer(restarts);
  js.Key("clean_exit").Bool(rc_run == 0);
  if (fd) fd->WriteJson(&js);
  js.Key("per_wearer").BeginArray();
  for (const auto& w : ws) {
    const WearerScore& s = score[w.name];
    js.BeginObject().Key("name").String(s.name).Key("gait").String(s.gait).Key("speed_mps").Number(w.sim->speed(), 4);
    js.Key("samples_received").Integer(s.received).Key("postures").Integer(s.postures);
    WearerScoreFields(s, &js);
    js.Key("stature_error_cm").Number(s.StatureErrorCm(), 4).Key("stance_foot_height_p95_cm").Number(s.StanceHeightP95Cm(), 4);
    js.Key("stance_skating_cm_s").Number(s.SkatingCmS(), 4).Key("root_jitter_p99_cm").Number(s.RootJitterP99Cm(), 4);
    js.Key("root_vertical_error_m").Number(s.RootVerticalErrorM(), 4);
    {
      std::lock_guard<std::mutex> l(mu);
      const auto r = root_replacements.find(w.name);
      js.Key("root_replacements").Integer(r != root_replacements.end() ? r->second : -1);  // -1: no health heard
      // fusiond answered a capture with every listed sensor live (false: it never did while the
      // wearer stood, and the scores above are of an unaligned body)
      js.Key("reference_pose_captured").Bool(field_rx.acked.count(w.name) > 0);
    }
    js.EndObject();
  }
  js.EndArray().EndObject();
  const std::string json = js.str();
  std::ofstream(out + "/summary.json") << json;

  std::printf("== summary (%s/summary.json)\n", out.c_str());
  std::printf("   samples published %lld, received %lld, lost %lld; %ld postures\n", static_cast<long long>(n_pub),
              static_cast<long long>(n_recv), static_cast<long long>(std::max<int64_t>(0, n_pub - n_recv)), postures);
  std::printf("   latency sample -> posture: p50 %.2f ms, p99 %.2f ms\n", p50, p99);
  PrintScores(ws, score);
  for (const auto& w : ws)
    if (!field_rx.acked.count(w.name))
      std::printf("   %s: fusiond never captured the reference pose while the wearer stood (a sensor not publishing "
                  "yet, see %s/logs): its scores are of an unaligned body\n", w.name.c_str(), out.c_str());
  if (fd) std::printf("%s", fd->Report().c_str());
  if (!no_render) std::printf("== wrote %s/demo.mp4, %s/demo.png, %s/demo_map.png\n", out.c_str(), out.c_str(), out.c_str());
  if (n_recv == 0) {
    std::fprintf(stderr, "mocap-demo: fusion received nothing (see %s/logs)\n", out.c_str());
    return 1;
  }
  return rc_run != 0 || rc_render != 0 || !log_intact ? 1 : 0;
}
