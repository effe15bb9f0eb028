// mocap-bench-stress: the attitude filter on the stress suite (simulation/stress_suite.h), a table
// per condition class: 9D and 6D, heading with and without its constant offset, inclination; the
// 9D heading against the same filter's 6D heading; another filter's output beside it (--from).
#include <sys/stat.h>
#include <zlib.h>

#include <cerrno>
#include <cstring>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "filter_cli.h"
#include "mocap/common/csv.h"
#include "mocap/common/flags.h"
#include "mocap/common/json.h"
#include "mocap/fusion/earth_frame.h"
#include "mocap/fusion/orientation_error.h"
#include "mocap/io/line_reader.h"
#include "mocap/io/progress.h"
#include "mocap/simulation/stress_suite.h"

using namespace mocap;

namespace {

constexpr double kDeg = 180.0 / M_PI;

// Per trial and filter: BROAD's metric (total, heading, inclination RMSE over the movement), the
// heading once its constant offset is removed (the circular mean over the movement).
struct Score {
  double total = NAN, heading = NAN, inclination = NAN, heading_aligned = NAN, total_aligned = NAN;
};

Score ScoreOf(const std::vector<Quat>& est_N, const simulation::StressRecording& r) {
  std::vector<fusion::OrientationError> e(est_N.size());
  for (size_t i = 0; i < e.size(); ++i) e[i] = fusion::ComputeOrientationError(est_N[i], r.truth[i]);
  const auto raw = fusion::Rmse(e, r.movement);
  const auto al = fusion::Rmse(fusion::HeadingAlignedErrors(est_N, r.truth, r.movement), r.movement);
  return {raw.total * kDeg, raw.heading * kDeg, raw.inclination * kDeg, al.heading * kDeg, al.total * kDeg};
}

std::vector<Quat> RunMocap(const fusion::FilterOptions& fo, const simulation::StressRecording& r, bool six_d) {
  auto o = fo;
  o.frame = "NED";
  auto f = fusion::MakeFilter(o);
  std::vector<Quat> q(r.t.size());
  const Vec3 nan3{NAN, NAN, NAN};
  for (size_t i = 0; i < r.t.size(); ++i) {
    f->Update(r.gyr[i], r.acc[i], six_d ? nan3 : r.mag[i], i ? r.t[i] - r.t[i - 1] : 0.0);
    q[i] = f->Orientation();
  }
  return q;
}

// Another filter's output (--from): DIR/<name>.9d.csv / .6d.csv, a header and t,qw,qx,qy,qz per
// row, body to ENU (as the written trials' truth).
std::vector<Quat> ReadOther(const std::string& dir, const simulation::StressRecording& r, bool six_d) {
  io::LineReader in(dir + "/" + r.name + (six_d ? ".6d.csv" : ".9d.csv"));
  std::string line, err;
  in.Next(&line);
  std::vector<Quat> q;
  double v[5];
  while (in.Next(&line)) {
    if (!csv::ParseNumbers(line, 5, v, &err)) throw std::runtime_error(in.path() + ":" + std::to_string(in.line_number()) + ": " + err);
    q.push_back(fusion::FrameToNed(Normalized(Quat{v[1], v[2], v[3], v[4]}), fusion::EarthFrame::kEnu));
  }
  if (q.size() != r.t.size())
    throw std::runtime_error(in.path() + ": " + std::to_string(q.size()) + " rows, the trial has " + std::to_string(r.t.size()));
  return q;
}

// BROAD's format: <name>.csv.gz (t, gyro rad/s, acc m/s^2, mag uT) and <name>.truth.csv.gz
// (t, q body to ENU, movement), so mocap-filter-eval and other filters' tools read the suite.
void WriteTrial(const std::string& dir, const simulation::StressRecording& r) {
  auto open = [&](const std::string& path) {
    gzFile f = gzopen(path.c_str(), "wb6");
    if (!f) throw std::runtime_error("cannot write " + path);
    return f;
  };
  gzFile a = open(dir + "/" + r.name + ".csv.gz"), b = open(dir + "/" + r.name + ".truth.csv.gz");
  gzputs(a, "t,gx,gy,gz,ax,ay,az,mx,my,mz\n");
  gzputs(b, "t,qw,qx,qy,qz,movement\n");
  char line[400];
  for (size_t i = 0; i < r.t.size(); ++i) {
    std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", r.t[i], r.gyr[i].x,
                  r.gyr[i].y, r.gyr[i].z, r.acc[i].x, r.acc[i].y, r.acc[i].z, r.mag[i].x, r.mag[i].y, r.mag[i].z);
    gzputs(a, line);
    const Quat q = fusion::NedToFrame(r.truth[i], fusion::EarthFrame::kEnu);
    std::snprintf(line, sizeof line, "%.6f,%.9f,%.9f,%.9f,%.9f,%d\n", r.t[i], q.w, q.x, q.y, q.z, r.movement[i] ? 1 : 0);
    gzputs(b, line);
  }
  if (gzclose(a) != Z_OK || gzclose(b) != Z_OK) throw std::runtime_error("cannot write the trial " + r.name + " into " + dir);
}

struct Trial {
  std::string condition;
  int index = 0;
  std::string name, description;
  int gyro_saturated = 0, accel_saturated = 0;
  Score m9, m6, o9, o6;
};

}  // namespace

int main(int argc, char** argv) {
  int trials_per = 4, threads = 2;
  double scale = 1.0;
  std::string write_dir, from, label = "other", json;
  fusion::FilterOptions fo;
  FlagParser flags("mocap-bench-stress",
                   "The attitude filter on the stress suite: randomised simulated recordings of one MARG sensor\n"
                   "(a board drawn per trial, calibrated by mocap-calibrate's procedure) in the conditions below,\n"
                   "deterministic seeds. Per condition the mean over its trials of BROAD's metric (RMSE over the\n"
                   "movement, deg): 9D total, heading, inclination; 6D inclination; the heading of 9D and 6D\n"
                   "once each one's constant offset is removed (6D's heading is arbitrary), and their ratio\n"
                   "(9D / 6D: above 1.10 the magnetometer made the heading worse). With --from, another filter's\n"
                   "output on the same trials beside it (tools/compare_vqf.py --stress runs VQF so).\n"
                   "Positional arguments select conditions by name; none = all.");
  flags.AddExit(exit_code::kOk, "scored");
  flags.AddExit(exit_code::kFailure, "a trial could not be made, written or read");
  flags.AddExit(exit_code::kUsage, "bad flags or an unknown condition");
  flags.AddInt("trials", 'n', &trials_per, "trials per condition");
  flags.AddDouble("scale", 0, &scale, "length of each trial's motion, relative (0.25: a quarter)");
  flags.AddString("write", 0, &write_dir, "DIR", "also write every trial in BROAD's format (<name>.csv.gz, <name>.truth.csv.gz)");
  flags.AddString("from", 0, &from, "DIR", "score another filter's output too: DIR/<name>.9d.csv and .6d.csv (t,qw,qx,qy,qz, body to ENU)");
  flags.AddString("label", 0, &label, "NAME", "that filter's name in the table");
  flags.AddString("json", 0, &json, "FILE", "also write every figure as JSON");
  flags.AddInt("threads", 'j', &threads, "trials made and scored in parallel");
  fusion::AddFilterFlags(&flags, &fo, /*io_flags=*/false);
  std::string epilog = "Conditions:\n";
  for (const auto& c : simulation::StressConditions()) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "  %-16s %s\n", c.c_str(), simulation::StressConditionText(c).c_str());
    epilog += buf;
  }
  flags.SetEpilog(epilog + "\n" + fusion::FilterFlagsEpilog());
  std::vector<std::string> conditions;
  try {
    conditions = flags.ParseOrExit(argc, argv);
    if (conditions.empty()) conditions = simulation::StressConditions();
    for (const auto& c : conditions) simulation::StressConditionText(c);
    if (trials_per < 1 || trials_per > 100) throw FlagError("--trials must be 1..100");
    if (!(scale > 0 && scale <= 10)) throw FlagError("--scale must be in (0, 10]");
    fusion::MakeFilter(fo);
  } catch (const std::exception& e) {
    std::cerr << "mocap-bench-stress: " << e.what() << "\n";
    return exit_code::kUsage;
  }
  if (!write_dir.empty() && mkdir(write_dir.c_str(), 0755) != 0 && errno != EEXIST) {
    std::cerr << "mocap-bench-stress: cannot create " << write_dir << ": " << std::strerror(errno) << "\n";
    return exit_code::kFailure;
  }
  std::vector<Trial> trials;
  for (const auto& c : conditions)
    for (int i = 0; i < trials_per; ++i) {
      Trial t;
      t.condition = c;
      t.index = i;
      trials.push_back(t);
    }

  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex mu;
  std::string failure;
  io::Progress bar("mocap-bench-stress");
  auto worker = [&] {
    for (size_t i; (i = next++) < trials.size();) {
      Trial& t = trials[i];
      try {
        const auto r = simulation::MakeStressRecording(t.condition, t.index, scale);
        t.name = r.name;
        t.description = r.description;
        t.gyro_saturated = r.gyro_saturated;
        t.accel_saturated = r.accel_saturated;
        if (!write_dir.empty()) WriteTrial(write_dir, r);
        t.m9 = ScoreOf(RunMocap(fo, r, false), r);
        t.m6 = ScoreOf(RunMocap(fo, r, true), r);
        if (!from.empty()) {
          t.o9 = ScoreOf(ReadOther(from, r, false), r);
          t.o6 = ScoreOf(ReadOther(from, r, true), r);
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> l(mu);
        failure = e.what();
      }
      std::lock_guard<std::mutex> l(mu);
      ++done;
      bar.Update(static_cast<double>(done) / trials.size(), std::to_string(done) + "/" + std::to_string(trials.size()) + " " + t.name);
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < std::max(1, threads); ++i) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  bar.Finish();
  if (!failure.empty()) {
    std::cerr << "mocap-bench-stress: " << failure << "\n";
    return exit_code::kFailure;
  }

  // Per trial, then the mean per condition.
  std::printf("%-18s %7s %7s %7s %7s | %7s %7s %6s", "trial", "9D tot", "9D head", "9D incl", "6D incl", "9D h.al", "6D h.al", "9D/6D");
  if (!from.empty()) std::printf(" | %-7.7s: %6s %6s %6s", label.c_str(), "9D tot", "9D inc", "6D inc");
  std::printf("  drawn\n");
  std::map<std::string, std::vector<const Trial*>> by;
  for (const auto& t : trials) {
    by[t.condition].push_back(&t);
    std::printf("%-18s %7.3f %7.3f %7.3f %7.3f | %7.3f %7.3f %6.2f", t.name.c_str(), t.m9.total, t.m9.heading,
                t.m9.inclination, t.m6.inclination, t.m9.heading_aligned, t.m6.heading_aligned,
                t.m9.heading_aligned / t.m6.heading_aligned);
    if (!from.empty()) std::printf(" | %7s  %6.3f %6.3f %6.3f", "", t.o9.total, t.o9.inclination, t.o6.inclination);
    std::printf("  %s%s\n", t.description.c_str(),
                t.gyro_saturated || t.accel_saturated
                    ? (" [saturated: gyro " + std::to_string(t.gyro_saturated) + ", acc " + std::to_string(t.accel_saturated) + "]").c_str()
                    : "");
  }
  auto mean = [](const std::vector<const Trial*>& v, auto get) {
    double s = 0;
    for (const Trial* t : v) s += get(*t);
    return s / v.size();
  };
  std::printf("\nmean per condition (%d trials each, --scale %g)\n", trials_per, scale);
  std::printf("%-18s %7s %7s %7s %7s | %7s %7s %6s", "condition", "9D tot", "9D head", "9D incl", "6D incl", "9D h.al", "6D h.al", "9D/6D");
  if (!from.empty()) std::printf(" | %-7.7s: %6s %6s %6s | %s", label.c_str(), "9D tot", "9D inc", "6D inc", "mocap/other 9D tot");
  std::printf("\n");
  Json j;
  j.BeginObject().Key("trials_per_condition").Number(trials_per).Key("scale").Number(scale, 4);
  if (!from.empty()) j.Key("other").String(label);
  j.Key("conditions").BeginArray();
  for (const auto& c : conditions) {
    const auto& v = by[c];
    const double t9 = mean(v, [](const Trial& t) { return t.m9.total; });
    const double h9 = mean(v, [](const Trial& t) { return t.m9.heading; });
    const double i9 = mean(v, [](const Trial& t) { return t.m9.inclination; });
    const double i6 = mean(v, [](const Trial& t) { return t.m6.inclination; });
    const double a9 = mean(v, [](const Trial& t) { return t.m9.heading_aligned; });
    const double a6 = mean(v, [](const Trial& t) { return t.m6.heading_aligned; });
    std::printf("%-18s %7.3f %7.3f %7.3f %7.3f | %7.3f %7.3f %6.2f", c.c_str(), t9, h9, i9, i6, a9, a6, a9 / a6);
    j.BeginObject().Key("condition").String(c).Key("total_9d").Number(t9, 4).Key("heading_9d").Number(h9, 4)
        .Key("inclination_9d").Number(i9, 4).Key("inclination_6d").Number(i6, 4)
        .Key("heading_aligned_9d").Number(a9, 4).Key("heading_aligned_6d").Number(a6, 4);
    if (!from.empty()) {
      const double ot = mean(v, [](const Trial& t) { return t.o9.total; });
      const double oi = mean(v, [](const Trial& t) { return t.o9.inclination; });
      const double o6 = mean(v, [](const Trial& t) { return t.o6.inclination; });
      const double oa9 = mean(v, [](const Trial& t) { return t.o9.heading_aligned; });
      const double oa6 = mean(v, [](const Trial& t) { return t.o6.heading_aligned; });
      std::printf(" | %7s  %6.3f %6.3f %6.3f | %.2f", "", ot, oi, o6, t9 / ot);
      j.Key("other_total_9d").Number(ot, 4).Key("other_inclination_9d").Number(oi, 4).Key("other_inclination_6d").Number(o6, 4)
          .Key("other_heading_aligned_9d").Number(oa9, 4).Key("other_heading_aligned_6d").Number(oa6, 4);
    }
    std::printf("\n");
    j.Key("trials").BeginArray();
    for (const Trial* t : v)
      j.BeginObject().Key("name").String(t->name).Key("drawn").String(t->description)
          .Key("total_9d").Number(t->m9.total, 4).Key("inclination_9d").Number(t->m9.inclination, 4)
          .Key("inclination_6d").Number(t->m6.inclination, 4).Key("heading_aligned_9d").Number(t->m9.heading_aligned, 4)
          .Key("heading_aligned_6d").Number(t->m6.heading_aligned, 4).EndObject();
    j.EndArray().EndObject();
  }
  j.EndArray().EndObject();
  if (!json.empty()) {
    std::ofstream out(json);
    out << j.str() << "\n";
    if (!out) {
      std::cerr << "mocap-bench-stress: cannot write " << json << "\n";
      return exit_code::kFailure;
    }
  }
  return exit_code::kOk;
}
