// mocap-filter-eval: scores an attitude filter on BROAD trials with BROAD's metric.
#include <dirent.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "filter_cli.h"
#include "mocap/common/csv.h"
#include "mocap/common/number.h"
#include "mocap/fusion/orientation_error.h"
#include "mocap/common/json.h"
#include "mocap/io/progress.h"
#include "mocap/io/line_reader.h"
#include "mocap/render/plot.h"

using namespace mocap;

namespace {

constexpr double kRad2Deg = 180.0 / M_PI;

struct Trial {
  std::string name;
  std::vector<double> t;
  std::vector<Vec3> gyr, acc, mag;
  std::vector<Quat> ref;
  std::vector<bool> movement;
  // results
  std::vector<fusion::OrientationError> err9, err6;
  fusion::ErrorRmse r9, r6;
  double h9 = 0, h6 = 0;  // heading RMSE once each one's constant offset is removed (6D's is arbitrary), rad
};

void Load(const std::string& dir, Trial* tr) {
  std::string line, err;
  {
    io::LineReader in(dir + "/" + tr->name + ".csv.gz");
    in.Next(&line);
    double v[10];
    while (in.Next(&line)) {
      if (!csv::ParseNumbers(line, 10, v, &err))
        throw std::runtime_error(in.path() + ":" + std::to_string(in.line_number()) + ": " + err);
      tr->t.push_back(v[0]);
      tr->gyr.push_back({v[1], v[2], v[3]});
      tr->acc.push_back({v[4], v[5], v[6]});
      tr->mag.push_back({v[7], v[8], v[9]});
    }
  }
  io::LineReader in(dir + "/" + tr->name + ".truth.csv.gz");
  in.Next(&line);
  double v[6];
  while (in.Next(&line)) {
    if (!csv::ParseNumbers(line, 6, v, &err))
      throw std::runtime_error(in.path() + ":" + std::to_string(in.line_number()) + ": " + err);
    tr->ref.push_back({v[1], v[2], v[3], v[4]});
    tr->movement.push_back(v[5] != 0);
  }
  if (tr->ref.size() != tr->t.size())
    throw std::runtime_error(tr->name + ": IMU and truth have different row counts");
}

std::vector<Quat> Run(const fusion::FilterOptions& fo, const Trial& tr, bool six_d) {
  auto o = fo;
  o.frame = "ENU";  // BROAD's truth frame
  auto f = fusion::MakeFilter(o);
  std::vector<Quat> q(tr.t.size());
  const Vec3 nan3{NAN, NAN, NAN};
  for (size_t i = 0; i < tr.t.size(); ++i) {
    const double dt = i ? tr.t[i] - tr.t[i - 1] : 0.0;
    f->Update(tr.gyr[i], tr.acc[i], six_d ? nan3 : tr.mag[i], dt);
    q[i] = f->Orientation();
  }
  return q;
}

// Another filter's output for a trial (--from): DIR/<trial>.9d.csv or .6d.csv, a header line
// and then t,qw,qx,qy,qz per input row (body to BROAD's ENU frame), scored as mocap's own.
std::vector<Quat> Read(const std::string& dir, const Trial& tr, bool six_d) {
  io::LineReader in(dir + "/" + tr.name + (six_d ? ".6d.csv" : ".9d.csv"));
  std::string line, err;
  in.Next(&line);
  std::vector<Quat> e;
  double v[5];
  while (in.Next(&line)) {
    if (!csv::ParseNumbers(line, 5, v, &err)) throw std::runtime_error(in.path() + ":" + std::to_string(in.line_number()) + ": " + err);
    if (e.size() >= tr.t.size()) throw std::runtime_error(in.path() + ": more rows than the trial's " + std::to_string(tr.t.size()));
    e.push_back(Normalized(Quat{v[1], v[2], v[3], v[4]}));
  }
  if (e.size() != tr.t.size())
    throw std::runtime_error(in.path() + ": " + std::to_string(e.size()) + " rows, the trial has " + std::to_string(tr.t.size()));
  return e;
}

std::vector<std::string> ListTrials(const std::string& dir) {
  std::vector<std::string> names;
  DIR* d = opendir(dir.c_str());
  if (!d) throw std::runtime_error("cannot open data folder " + dir);
  while (dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    const std::string suf = ".csv.gz", tsuf = ".truth.csv.gz";
    if (n.size() > tsuf.size() && n.compare(n.size() - tsuf.size(), tsuf.size(), tsuf) == 0) continue;
    if (n.size() > suf.size() && n.compare(n.size() - suf.size(), suf.size(), suf) == 0)
      names.push_back(n.substr(0, n.size() - suf.size()));
  }
  closedir(d);
  std::sort(names.begin(), names.end());
  return names;
}

int TrialNumber(const std::string& name) {
  size_t digits = 0;
  while (digits < name.size() && digits < 9 && std::isdigit(static_cast<unsigned char>(name[digits]))) ++digits;
  int n = 0;
  return ParseInteger(std::string_view(name).substr(0, digits), &n) ? n : 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = "../shared/data/broad", png = "broad_eval.png", json, from, label;
  int threads = 2;
    fusion::FilterOptions fo;
  FlagParser flags("mocap-filter-eval",
                   "Scores an attitude filter on BROAD trials (IMU + optical truth) with BROAD's metric:\n"
                   "per trial the RMSE of the total, heading and inclination error over the samples flagged\n"
                   "'movement' (NaN truth ignored), then the mean over trials. Runs every trial 9D and 6D,\n"
                   "prints a table, draws the error over time into a PNG. Positional arguments select\n"
                   "trials by name prefix (e.g. 28 30); none = every trial in --data.");
  flags.AddExit(exit_code::kOk, "scored");
  flags.AddExit(exit_code::kFailure, "no trial found, or a trial could not be read");
  flags.AddExit(exit_code::kUsage, "bad flags");
  flags.AddString("data", 'd', &data, "DIR", "folder with <trial>.csv.gz and <trial>.truth.csv.gz");
  flags.AddString("png", 0, &png, "FILE", "error-over-time picture ('' = none)");
  flags.AddString("json", 0, &json, "FILE", "also write the figures as JSON");
  flags.AddInt("threads", 'j', &threads, "trials evaluated in parallel");
  flags.AddString("from", 0, &from, "DIR",
                  "score another filter's output instead of running one: DIR/<trial>.9d.csv and .6d.csv, a header\n"
                  "and t,qw,qx,qy,qz per input row (body to ENU); tools/compare_vqf.py writes them for VQF");
  flags.AddString("label", 0, &label, "NAME", "the scored filter's name in the table and JSON (default: --filter, or 'from DIR')");
  fusion::AddFilterFlags(&flags, &fo, /*io_flags=*/false);
  flags.SetEpilog(fusion::FilterFlagsEpilog());
  std::vector<Trial> trials;
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    fusion::MakeFilter(fo);  // validate once
    for (const auto& n : ListTrials(data)) {
      bool want = pos.empty();
      for (const auto& p : pos) want |= n.compare(0, p.size(), p) == 0;
      if (want) trials.push_back(Trial{n, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}});
    }
    if (trials.empty()) throw std::runtime_error("no trials found in " + data);
  } catch (const std::exception& e) {
    std::cerr << "mocap-filter-eval: " << e.what() << "\n";
    return 2;
  }

  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex mu;
  io::Progress bar("mocap-filter-eval");
  std::string failure;
  auto worker = [&] {
    for (size_t i; (i = next++) < trials.size();) {
      Trial& tr = trials[i];
      try {
        Load(data, &tr);
        const std::vector<Quat> q9 = from.empty() ? Run(fo, tr, false) : Read(from, tr, false);
        const std::vector<Quat> q6 = from.empty() ? Run(fo, tr, true) : Read(from, tr, true);
        tr.err9.resize(q9.size());
        tr.err6.resize(q6.size());
        for (size_t k = 0; k < q9.size(); ++k) {
          tr.err9[k] = fusion::ComputeOrientationError(q9[k], tr.ref[k]);
          tr.err6[k] = fusion::ComputeOrientationError(q6[k], tr.ref[k]);
        }
        tr.r9 = fusion::Rmse(tr.err9, tr.movement);
        tr.r6 = fusion::Rmse(tr.err6, tr.movement);
        tr.h9 = fusion::Rmse(fusion::HeadingAlignedErrors(q9, tr.ref, tr.movement), tr.movement).heading;
        tr.h6 = fusion::Rmse(fusion::HeadingAlignedErrors(q6, tr.ref, tr.movement), tr.movement).heading;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> l(mu);
        failure = e.what();
      }
      std::lock_guard<std::mutex> l(mu);
      ++done;
      bar.Update(static_cast<double>(done) / static_cast<double>(trials.size()),
                 std::to_string(done) + "/" + std::to_string(trials.size()) + " " + tr.name);
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < std::max(1, threads); ++i) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  bar.Finish();
  if (!failure.empty()) {
    std::cerr << "mocap-filter-eval: " << failure << "\n";
    return 1;
  }

  struct Group {
    std::string name;
    std::function<bool(int)> in;
  };
  const std::vector<Group> groups = {
      {"mean, all trials", [](int) { return true; }},
      {"mean, undisturbed (01-15)", [](int n) { return n < 20; }},
      {"mean, disturbed (24-36)", [](int n) { return n >= 20; }},
      {"mean, magnet (28-36)", [](int n) { return n >= 28; }},
  };
  if (label.empty()) label = from.empty() ? fo.filter : "from " + from;
  std::printf("filter %s; errors in degrees (RMSE over movement samples)\n", label.c_str());
  std::printf("%-46s %8s %8s %8s | %8s %8s | %8s %8s\n", "trial", "9D tot", "9D head", "9D incl", "6D incl", "6D tot",
              "9D h.al", "6D h.al");
  auto row = [](const std::string& name, double a, double b, double c, double d, double e, double f, double g) {
    std::printf("%-46s %8.3f %8.3f %8.3f | %8.3f %8.3f | %8.3f %8.3f\n", name.c_str(), a, b, c, d, e, f, g);
  };
  for (const auto& tr : trials)
    row(tr.name, tr.r9.total * kRad2Deg, tr.r9.heading * kRad2Deg, tr.r9.inclination * kRad2Deg,
        tr.r6.inclination * kRad2Deg, tr.r6.total * kRad2Deg, tr.h9 * kRad2Deg, tr.h6 * kRad2Deg);
  Json js;
  js.BeginObject().Key("filter").String(label).Key("trials").BeginArray();
  for (const auto& tr : trials)
    js.BeginObject().Key("name").String(tr.name).Key("total_9d").Number(tr.r9.total * kRad2Deg, 4)
        .Key("heading_9d").Number(tr.r9.heading * kRad2Deg, 4).Key("inclination_9d").Number(tr.r9.inclination * kRad2Deg, 4)
        .Key("total_6d").Number(tr.r6.total * kRad2Deg, 4).Key("inclination_6d").Number(tr.r6.inclination * kRad2Deg, 4)
        .Key("heading_aligned_9d").Number(tr.h9 * kRad2Deg, 4).Key("heading_aligned_6d").Number(tr.h6 * kRad2Deg, 4).EndObject();
  js.EndArray().Key("groups").BeginArray();
  for (const auto& g : groups) {
    double s[7] = {0, 0, 0, 0, 0, 0, 0};
    int n = 0;
    for (const auto& tr : trials) {
      if (!g.in(TrialNumber(tr.name))) continue;
      s[0] += tr.r9.total; s[1] += tr.r9.heading; s[2] += tr.r9.inclination;
      s[3] += tr.r6.inclination; s[4] += tr.r6.total;
      s[5] += tr.h9; s[6] += tr.h6;
      ++n;
    }
    if (n == 0) continue;
    for (double& v : s) v = v / n * kRad2Deg;
    row(g.name + " (" + std::to_string(n) + ")", s[0], s[1], s[2], s[3], s[4], s[5], s[6]);
    js.BeginObject().Key("name").String(g.name).Key("trials").Integer(n).Key("total_9d").Number(s[0], 4)
        .Key("heading_9d").Number(s[1], 4).Key("inclination_9d").Number(s[2], 4).Key("inclination_6d").Number(s[3], 4)
        .Key("total_6d").Number(s[4], 4)
        .Key("heading_aligned_9d").Number(s[5], 4).Key("heading_aligned_6d").Number(s[6], 4).EndObject();
  }
  js.EndArray().EndObject();
  if (!json.empty()) std::ofstream(json) << js.str();

  if (!png.empty()) {
    std::vector<cv::Mat> panels;
    for (const auto& tr : trials) {
      // 6D inclination first and wide: where it equals the 9D one (the mocap filter's magnetometer
      // only turns about the vertical) the 9D line runs on top of it.
      render::Series inc6{tr.t, {}, cv::Scalar(150, 150, 255), "6D incl.", 3};
      render::Series tot{tr.t, {}, cv::Scalar(200, 90, 20), "9D total"};
      render::Series head{tr.t, {}, cv::Scalar(0, 150, 230), "9D heading"};
      render::Series inc{tr.t, {}, cv::Scalar(40, 140, 40), "9D incl."};
      for (size_t i = 0; i < tr.t.size(); ++i) {
        tot.y.push_back(tr.err9[i].total * kRad2Deg);
        head.y.push_back(tr.err9[i].heading * kRad2Deg);
        inc.y.push_back(tr.err9[i].inclination * kRad2Deg);
        inc6.y.push_back(tr.err6[i].inclination * kRad2Deg);
      }
      render::PlotOptions po;
      char title[160];
      std::snprintf(title, sizeof title, "%s  9D %.2f / 6D incl %.2f deg", tr.name.c_str(),
                    tr.r9.total * kRad2Deg, tr.r6.inclination * kRad2Deg);
      po.title = title;
      po.x_label = "t [s]";
      po.y_label = "deg";
      po.y_min = 0;
      po.y_max = 8;
      for (size_t i = 0; i < tr.t.size();) {  // shade the evaluated (movement) spans
        if (!tr.movement[i]) { ++i; continue; }
        size_t j = i;
        while (j < tr.t.size() && tr.movement[j]) ++j;
        po.shaded_x.push_back({tr.t[i], tr.t[j - 1]});
        i = j;
      }
      panels.push_back(render::PlotSeries({inc6, tot, head, inc}, po, 640, 260));
    }
    const cv::Mat img = render::Tile(panels, panels.size() > 1 ? 2 : 1);
    if (!cv::imwrite(png, img)) {
      std::cerr << "mocap-filter-eval: " << io::CannotWrite(png, "OpenCV cannot encode it (want .png)") << "\n";
      return 1;
    }
    std::fprintf(stderr, "wrote %s\n", png.c_str());
  }
  return 0;
}
