// mocap-filter: offline attitude filter over a CSV of MARG samples.
//   in : t,gx,gy,gz,ax,ay,az,mx,my,mz   (s, rad/s, m/s^2 specific force, any mag unit; nan mag = 6D)
//   out: t,qw,qx,qy,qz                  (body-to-earth unit quaternion, one row per input row)
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "filter_cli.h"
#include "mocap/common/limits.h"
#include "mocap/common/csv.h"
#include "mocap/io/line_reader.h"

using namespace mocap;

namespace {

constexpr const char* kSummary =
    "Runs an attitude filter over MARG samples.\n"
    "Input (plain or gzip CSV, -i FILE or stdin) has the header t,gx,gy,gz,ax,ay,az,mx,my,mz:\n"
    "t in s (increasing; dt is taken from it), gyro rad/s, accelerometer m/s^2 specific force, magnetometer\n"
    "in any consistent unit, nan in mx,my,mz for no magnetometer (6D). Columns are found by name; others\n"
    "are ignored. Output (-o FILE or stdout): t,qw,qx,qy,qz, the body-to-earth unit quaternion (scalar\n"
    "first, v_earth = q v_body q*), one row per input row. A malformed row is an error that names its line,\n"
    "unless --skip-bad, which skips it (no output row) and reports the count on stderr.";

struct Out {
  FILE* f = stdout;
  ~Out() {
    if (f && f != stdout) std::fclose(f);
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string input = "-", output = "-";
  bool skip_bad = false , quiet = false;
  fusion::FilterOptions fo;
  FlagParser flags("mocap-filter", kSummary);
  flags.AddExit(exit_code::kOk, "filtered");
  flags.AddExit(exit_code::kFailure, "the input could not be read or the output written");
  flags.AddExit(exit_code::kUsage, "bad flags or filter parameters");
  flags.AddString("input-file", 'i', &input, "FILE", "input CSV (gzip accepted), - = stdin");
  flags.AddString("output-file", 'o', &output, "FILE", "output CSV, - = stdout");
  flags.AddBool("skip-bad", 0, &skip_bad, "skip and count malformed rows instead of failing");
  flags.AddBool("quiet", 'q', &quiet, "no summary on stderr");
  fusion::AddFilterFlags(&flags, &fo);
  flags.SetEpilog(fusion::FilterFlagsEpilog());
  std::unique_ptr<fusion::OrientationFilter> filter;
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (!pos.empty()) throw FlagError("unexpected argument '" + pos[0] + "' (use -i FILE)");
    filter = fusion::MakeFilter(fo);
  } catch (const std::exception& e) {
    std::cerr << "mocap-filter: " << e.what() << "\n";
    return 2;
  }

  Out out;
  if (output != "-") {
    out.f = std::fopen(output.c_str(), "w");
    if (!out.f) {
      std::perror(("mocap-filter: cannot write " + output).c_str());
      return 1;
    }
  }
  try {
    io::LineReader in(input);
    std::string line;
    if (!in.Next(&line)) throw std::runtime_error(input + ": empty input, expected a header line");
    const auto idx = csv::HeaderIndex(line, {"t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"});
    for (size_t i = 0; i < idx.size(); ++i)
      if (idx[i] < 0)
        throw std::runtime_error(input + ":1: header lacks column '" +
                                 std::string(i == 0 ? "t" : "gx,gy,gz,ax,ay,az,mx,my,mz") +
                                 "' (want t,gx,gy,gz,ax,ay,az,mx,my,mz)");
    const int ncols = static_cast<int>(csv::Split(line).size());
    std::fputs("t,qw,qx,qy,qz\n", out.f);
    std::vector<double> v(ncols);
    long rows = 0, bad = 0, out_of_range = 0;
    double t_prev = NAN;
    std::string err;
    char buf[256];
    while (in.Next(&line)) {
      if (line.empty()) continue;
      if (!csv::ParseNumbers(line, ncols, v.data(), &err) || !std::isfinite(v[idx[0]])) {
        if (err.empty()) err = "t is not finite";
        if (!skip_bad)
          throw std::runtime_error(input + ":" + std::to_string(in.line_number()) + ": " + err);
        ++bad;
        err.clear();
        continue;
      }
      const double t = v[idx[0]];
      const Vec3 g{v[idx[1]], v[idx[2]], v[idx[3]]}, a{v[idx[4]], v[idx[5]], v[idx[6]]};
      Vec3 m{v[idx[7]], v[idx[8]], v[idx[9]]};
      if (fo.six_d) m = {NAN, NAN, NAN};
      const double dt = std::isfinite(t_prev) ? t - t_prev : 0.0;
      // Beyond any worn sensor's range (mocap::limits): not integrated, the orientation is held
      // for this row and the next sample integrates over the gap.
      if (!limits::Within(g, limits::kMaxGyroRadS) || !limits::Within(a, limits::kMaxAccelMs2)) {
        ++out_of_range;
      } else {
        filter->Update(g, a, m, dt);
        if (!(dt < 0)) t_prev = t;
      }
      const Quat q = filter->Orientation();
      const int n = std::snprintf(buf, sizeof buf, "%s,%.9g,%.9g,%.9g,%.9g\n",
                                  csv::FormatDouble(t, 12).c_str(), q.w, q.x, q.y, q.z);
      std::fwrite(buf, 1, static_cast<size_t>(n), out.f);
      ++rows;
    }
    if (std::ferror(out.f)) throw std::runtime_error("write error on " + output);
    if (!quiet) {
      std::fprintf(stderr, "mocap-filter: %ld rows, filter %s, frame %s", rows, fo.filter.c_str(), fo.frame.c_str());
      if (bad) std::fprintf(stderr, ", %ld malformed rows skipped", bad);
      std::fprintf(stderr, "\n");
    }
    if (out_of_range)
      std::fprintf(stderr,
                   "mocap-filter: warning: %ld samples out of range (a gyro component beyond %.0f rad/s or an "
                   "accelerometer component beyond %.0f m/s^2) were not integrated (orientation held)\n",
                   out_of_range, limits::kMaxGyroRadS, limits::kMaxAccelMs2);
  } catch (const std::exception& e) {
    std::cerr << "mocap-filter: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
