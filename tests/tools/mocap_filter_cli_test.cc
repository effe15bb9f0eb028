// Drives the real mocap-filter executable on files: the fixed I/O contract, gzip, stdin, 6D, frames
// and the errors for malformed rows.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "../fusion/marg_test_signals.h"
#include "mocap/common/csv.h"

namespace {

using mocap::Quat;
using mocap::Vec3;

struct Result {
  int exit_code;
  std::string out, err;
};

std::string TempDir() {
  static std::string dir = [] {
    char tmpl[] = "/tmp/mocap_cli_test_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return dir;
}

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

Result RunCli(const std::string& args) {
  const std::string out = TempDir() + "/stdout", err = TempDir() + "/stderr";
  const std::string cmd = std::string(MOCAP_FILTER_BIN) + " " + args + " >" + out + " 2>" + err;
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, Slurp(out), Slurp(err)};
}

// A 20 s recording of a rotating board, as the CSV contract describes.
std::string MakeCsv(bool six_d) {
  const auto tr = mocap::testing::ConstantRate(mocap::FromEulerZYX({0.2, 0.1, 0.3}), {1, 0, 1}, 0.5);
  const auto s = mocap::testing::Generate(tr, 0, 20, 100);
  std::string csv = "t,gx,gy,gz,ax,ay,az,mx,my,mz\n";
  char line[512];
  for (const auto& x : s) {
    std::snprintf(line, sizeof line, "%.4f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%s,%s,%s\n", x.t, x.gyr.x, x.gyr.y,
                  x.gyr.z, x.acc.x, x.acc.y, x.acc.z, six_d ? "nan" : mocap::csv::FormatDouble(x.mag.x).c_str(),
                  six_d ? "nan" : mocap::csv::FormatDouble(x.mag.y).c_str(),
                  six_d ? "nan" : mocap::csv::FormatDouble(x.mag.z).c_str());
    csv += line;
  }
  return csv;
}

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

std::vector<std::vector<double>> ParseOutput(const std::string& out) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(out);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,qw,qx,qy,qz");
  std::string err;
  while (std::getline(in, line)) {
    std::vector<double> v(5);
    EXPECT_TRUE(mocap::csv::ParseNumbers(line, 5, v.data(), &err)) << err;
    rows.push_back(v);
  }
  return rows;
}

TEST(MocapFilterCli, OneUnitQuaternionRowPerInputRowAndAccurate) {
  const std::string in = Write("in.csv", MakeCsv(false));
  const Result r = RunCli("-i " + in);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = ParseOutput(r.out);
  ASSERT_EQ(rows.size(), 2001u);
  const auto tr = mocap::testing::ConstantRate(mocap::FromEulerZYX({0.2, 0.1, 0.3}), {1, 0, 1}, 0.5);
  for (const auto& v : rows) {
    const Quat q{v[1], v[2], v[3], v[4]};
    EXPECT_NEAR(mocap::Norm(q), 1.0, 1e-8);
    EXPECT_LT(mocap::testing::AngleDeg(q, tr.q(v[0])), 0.2) << "t=" << v[0];
  }
}

// A corrupt sample of 1e200 (gyro) or 1e6 m/s^2 (accelerometer) is not integrated: no NaN, the
// same orientation as without it, and a warning that says how many.
TEST(MocapFilterCli, AbsurdValuesAreRejectedWithAWarning) {
  std::string csv = MakeCsv(false);
  std::istringstream in(csv);
  std::string out_text, line;
  for (int i = 0; std::getline(in, line); ++i) {
    if (i == 400 || i == 900) {
      auto fields = line;
      const size_t c1 = fields.find(','), c2 = fields.find(',', c1 + 1);
      fields = fields.substr(0, c1 + 1) + (i == 400 ? "1e200" : "3") + fields.substr(c2);
      if (i == 900) {  // accelerometer x = 1e6
        const size_t a1 = line.find(',', line.find(',', line.find(',', line.find(',') + 1) + 1) + 1);
        const size_t a2 = line.find(',', a1 + 1);
        fields = line.substr(0, a1 + 1) + "1e6" + line.substr(a2);
      }
      line = fields;
    }
    out_text += line + "\n";
  }
  const Result r = RunCli("-i " + Write("absurd.csv", out_text));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("2 samples out of range"), std::string::npos) << r.err;
  const auto rows = ParseOutput(r.out);
  ASSERT_EQ(rows.size(), 2001u);
  const auto tr = mocap::testing::ConstantRate(mocap::FromEulerZYX({0.2, 0.1, 0.3}), {1, 0, 1}, 0.5);
  for (const auto& v : rows) {
    const Quat q{v[1], v[2], v[3], v[4]};
    ASSERT_TRUE(std::isfinite(q.w)) << "t=" << v[0];
    EXPECT_LT(mocap::testing::AngleDeg(q, tr.q(v[0])), 0.5) << "t=" << v[0];
  }
}

TEST(MocapFilterCli, GzipStdinAndFileGiveTheSameOutput) {
  const std::string csv = MakeCsv(false);
  const std::string plain = Write("p.csv", csv);
  const std::string gz = TempDir() + "/p.csv.gz";
  gzFile f = gzopen(gz.c_str(), "wb");
  gzwrite(f, csv.data(), static_cast<unsigned>(csv.size()));
  gzclose(f);
  const Result a = RunCli("-i " + plain), b = RunCli("-i " + gz), c = RunCli("< " + gz);
  const Result d = RunCli("-i " + plain + " -o " + TempDir() + "/o.csv");
  ASSERT_EQ(a.exit_code, 0);
  EXPECT_EQ(a.out, b.out);
  EXPECT_EQ(a.out, c.out);
  EXPECT_EQ(a.out, Slurp(TempDir() + "/o.csv"));
}

TEST(MocapFilterCli, EnuFrameAndSixD) {
  const std::string in = Write("in6.csv", MakeCsv(true));
  const Result ned = RunCli("-i " + in), enu = RunCli("-i " + in + " --frame ENU");
  ASSERT_EQ(ned.exit_code, 0) << ned.err;
  ASSERT_EQ(enu.exit_code, 0) << enu.err;
  const auto rn = ParseOutput(ned.out), re = ParseOutput(enu.out);
  ASSERT_EQ(rn.size(), re.size());
  // ENU = q_EN * NED: body z axis swaps x/y and flips z.
  const Quat qn{rn.back()[1], rn.back()[2], rn.back()[3], rn.back()[4]};
  const Quat qe{re.back()[1], re.back()[2], re.back()[3], re.back()[4]};
  const Vec3 zn = mocap::Rotate(qn, {0, 0, 1}), ze = mocap::Rotate(qe, {0, 0, 1});
  EXPECT_NEAR(ze.x, zn.y, 1e-6);
  EXPECT_NEAR(ze.z, -zn.z, 1e-6);
  // 6D inclination is right: the body's down in NED matches the truth's.
  const auto tr = mocap::testing::ConstantRate(mocap::FromEulerZYX({0.2, 0.1, 0.3}), {1, 0, 1}, 0.5);
  const Vec3 d_est = mocap::RotateInverse(qn, {0, 0, 1}), d_true = mocap::RotateInverse(tr.q(20), {0, 0, 1});
  EXPECT_LT(std::acos(std::min(1.0, mocap::Dot(d_est, d_true))) * 180 / M_PI, 0.2);
}

TEST(MocapFilterCli, MalformedRowIsAnErrorNamingTheLine) {
  std::string csv = MakeCsv(false);
  // Break line 6 (header is line 1).
  size_t pos = 0;
  for (int i = 0; i < 5; ++i) pos = csv.find('\n', pos) + 1;
  csv.insert(pos, "0.0405,1,2,garbage,4,5,6,7,8,9\n");
  const std::string in = Write("bad.csv", csv);
  const Result r = RunCli("-i " + in);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(":6:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("field 4"), std::string::npos) << r.err;
  const Result s = RunCli("-i " + in + " --skip-bad");
  EXPECT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(ParseOutput(s.out).size(), 2001u);
  EXPECT_NE(s.err.find("1 malformed rows skipped"), std::string::npos) << s.err;
}

TEST(MocapFilterCli, HeaderAndFlagErrors) {
  const std::string in = Write("hdr.csv", "time,gx,gy\n1,2,3\n");
  const Result r = RunCli("-i " + in);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("header lacks column"), std::string::npos) << r.err;
  EXPECT_EQ(RunCli("--frame XYZ").exit_code, 2);
  EXPECT_NE(RunCli("--frame XYZ").err.find("--frame"), std::string::npos);
  EXPECT_EQ(RunCli("--param tau_acc=-1 -i " + in).exit_code, 2);
  EXPECT_NE(RunCli("--param tau_acc=-1 -i " + in).err.find("tau_acc"), std::string::npos);
  EXPECT_EQ(RunCli("--param nosuch=1").exit_code, 2);
  EXPECT_EQ(RunCli("-i /nonexistent/file.csv").exit_code, 1);
  const Result h = RunCli("--help");
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.out.find("--skip-bad"), std::string::npos);
  EXPECT_NE(h.out.find("tau_acc"), std::string::npos);
}

TEST(MocapFilterCli, PaperFilterRunsBothForms) {
  const std::string in = Write("pp.csv", MakeCsv(false));
  const Result a = RunCli("-i " + in + " --filter paper --form full --gain 2 --rho 0.5");
  const Result b = RunCli("-i " + in + " --filter paper --form reduced --gain 2 --rho 0.5");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(ParseOutput(a.out).size(), 2001u);
}

}  // namespace

// mocap-filter-eval --from scores another filter's output exactly as it scores mocap's own: mocap's
// output for the bundled BROAD trial, written by mocap-filter (ENU), scores as mocap-filter-eval's
// own run of it; a file that is short of the trial's rows is an error naming it.
TEST(MocapFilterEval, ScoresAnotherFiltersOutputAsItsOwn) {
  const std::string data = std::string(MOCAP_TEST_DATA_DIR) + "/broad", trial = "36_disturbed_attached_magnet_5cm";
  const std::string from = TempDir() + "/from";
  mkdir(from.c_str(), 0755);
  const Result r9 = RunCli("-q --frame ENU -i " + data + "/" + trial + ".csv.gz -o " + from + "/" + trial + ".9d.csv");
  const Result r6 = RunCli("-q --frame ENU --6d -i " + data + "/" + trial + ".csv.gz -o " + from + "/" + trial + ".6d.csv");
  ASSERT_EQ(r9.exit_code, 0) << r9.err;
  ASSERT_EQ(r6.exit_code, 0) << r6.err;
  auto eval = [&](const std::string& extra, const std::string& json) {
    const std::string cmd = std::string(MOCAP_FILTER_EVAL_BIN) + " --data " + data + " --png '' --json " + json + " " + extra + " >" +
                            TempDir() + "/eval.out 2>&1";
    const int st = std::system(cmd.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  };
  const std::string own = TempDir() + "/own.json", other = TempDir() + "/from.json";
  ASSERT_EQ(eval("", own), 0) << Slurp(TempDir() + "/eval.out");
  ASSERT_EQ(eval("--from " + from + " --label again", other), 0) << Slurp(TempDir() + "/eval.out");
  auto number = [](const std::string& json, const std::string& key) {
    const size_t at = json.find("\"" + key + "\": ");
    return at == std::string::npos ? NAN : std::stod(json.substr(at + key.size() + 4));
  };
  const std::string a = Slurp(own), b = Slurp(other);
  EXPECT_NE(b.find("\"filter\": \"again\""), std::string::npos) << b;
  for (const char* k : {"total_9d", "heading_9d", "inclination_9d", "inclination_6d"})
    EXPECT_NEAR(number(b, k), number(a, k), 0.002) << k;  // (the CSV's 9 decimals)
  // A file short of the trial's rows: refused, named.
  {
    std::ifstream in(from + "/" + trial + ".6d.csv");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(from + "/" + trial + ".6d.csv") << text.substr(0, text.rfind('\n', text.size() / 2) + 1);
  }
  EXPECT_EQ(eval("--from " + from, other), 1);
  EXPECT_NE(Slurp(TempDir() + "/eval.out").find(trial + ".6d.csv"), std::string::npos) << Slurp(TempDir() + "/eval.out");
}
