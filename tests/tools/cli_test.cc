// Every executable speaks the same command line: --help (one "Usage:" line, the options, an
// "Exit codes:" section), --version, an unknown flag or a malformed number is exit 2 with the flag
// named, never a crash. The executables are the build's own (MOCAP_CLI_BINS).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::vector<std::string> Bins() {
  std::vector<std::string> out;
  std::stringstream ss(MOCAP_CLI_BINS);
  for (std::string b; std::getline(ss, b, ';');)
    if (!b.empty()) out.push_back(b);
  return out;
}

struct Result {
  int code = -1;
  std::string out, err;
};

Result Exec(const std::string& bin, const std::string& args) {
  // Files of this process's own (ctest runs the Cli tests side by side).
  static int n = 0;
  const std::string stem = ::testing::TempDir() + "/cli_" + std::to_string(getpid()) + "_" + std::to_string(n++);
  const std::string o = stem + ".out", e = stem + ".err";
  const std::string cmd = "timeout 20 " + bin + " " + args + " >" + o + " 2>" + e + " </dev/null";
  const int st = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  auto slurp = [](const std::string& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  r.out = slurp(o);
  r.err = slurp(e);
  std::remove(o.c_str());
  std::remove(e.c_str());
  return r;
}

std::string Name(const std::string& path) { return path.substr(path.find_last_of('/') + 1); }

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(Cli, EveryExecutableHasHelpVersionAndExitCodes) {
  const auto bins = Bins();
  ASSERT_EQ(bins.size(), static_cast<size_t>(MOCAP_CLI_COUNT));
  ASSERT_GE(bins.size(), 14u);  // the benches are optional (MOCAP_BUILD_BENCHMARKS)
  for (const auto& b : bins) {
    SCOPED_TRACE(b);
    const Result h = Exec(b, "--help");
    EXPECT_EQ(h.code, 0) << h.err;
    EXPECT_EQ(h.out.rfind("Usage: ", 0), 0u) << h.out.substr(0, 200);
    EXPECT_EQ(Count(h.out, "Usage"), 1u);
    EXPECT_NE(h.out.find("\nExit codes:\n  0  "), std::string::npos);
    EXPECT_NE(h.out.find("--version"), std::string::npos);
    // A default said once: in the help text or in brackets, not both.
    std::istringstream lines(h.out);
    for (std::string l; std::getline(lines, l);)
      EXPECT_FALSE(l.find("(default") != std::string::npos && l.find("[default:") != std::string::npos) << l;
    const Result v = Exec(b, "--version");
    EXPECT_EQ(v.code, 0);
    EXPECT_EQ(v.out, Name(b) + " " + MOCAP_VERSION "\n");
    EXPECT_EQ(Exec(b, "-V").out, v.out);
  }
}

TEST(Cli, UnknownFlagsAndMalformedNumbersAreExit2NamingTheFlag) {
  for (const auto& b : Bins()) {
    SCOPED_TRACE(b);
    const Result u = Exec(b, "--no-such-flag");
    EXPECT_EQ(u.code, 2) << u.err;
    EXPECT_NE(u.err.find("--no-such-flag"), std::string::npos) << u.err;
    EXPECT_EQ(u.err.rfind(Name(b) + ": ", 0), 0u) << u.err;
  }
  // Numbers go through one parser: the whole text, finite, in range.
  struct Case {
    const char* bin;
    const char* args;
    const char* named;
  };
  const std::vector<Case> cases = {
      {"mocap-bench-sensord", "--seconds 1 abc", "RATE"},
      {"mocap-bench-sensord", "--seconds x", "--seconds"},
      {"mocap-bench-ops", "scale --seconds 1e400", "--seconds"},
      {"mocap-bench-ops", "scale 5x", "N"},
      {"mocap-bench-attack", "--seconds nan", "--seconds"},
      {"mocap-bench-calibration", "12abc", "BOARDS"},
      {"mocap-posture-bench", "--seed -1 x.bvh", "--seed"},
      {"mocap-bench-root", "--seed 99999999999999999999999", "--seed"},
      {"mocap-fusiond", "--rate 10hz", "rate_hz"},
      {"mocap-sensord", "--set rate_hz=inf", "rate_hz"},
      {"mocap-render", "--fps ' 25'", "--fps"},
      {"mocap-nmea-replay", "--loops 3000000000 f.nmea", "--loops"},
      {"mocap-record", "--duration 0x10 f.log", "--duration"},
      {"mocap-vmc", "--dest ann=h --rate 10hz", "--rate"},
      {"mocap-vmc", "--dest ann=h:99999", "--dest"},
      {"mocap-bench-vmc", "--seconds 1e9", "--seconds"},
      {"mocap-bench-export", "--minutes 0", "--minutes"},
      {"mocap-bridge", "--wearer ann --broker h:0", "--broker"},
      {"mocap-bridge", "--role middle", "--role"},
  };
  const auto bins = Bins();
  for (const auto& c : cases) {
    std::string path;
    for (const auto& b : bins)
      if (Name(b) == c.bin) path = b;
    if (path.empty()) continue;  // a bench not built (MOCAP_BUILD_BENCHMARKS=OFF)
    SCOPED_TRACE(std::string(c.bin) + " " + c.args);
    const Result r = Exec(path, c.args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(c.named), std::string::npos) << r.err;
  }
}

// The help shown in the READMEs is the executables' own (scripts/update-help-docs.py rewrites it).
TEST(Cli, HelpBlocksInTheReadmesAreTheExecutablesOwn) {
  const auto bins = Bins();
  int blocks = 0;
  for (const char* md : {"README.md", "ops/README.md", "fusion/README.md", "sensor_daemon/README.md",
                         "positioning/README.md", "avatar_renderer/README.md", "lcmtypes/README.md", "fuzz/README.md",
                         "interchange/README.md", "python/README.md", "link/README.md"}) {
    std::ifstream f(std::string(MOCAP_SOURCE_DIR) + "/" + md);
    if (!f) continue;
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string text = ss.str();
    for (size_t at = text.find("```\nUsage: mocap-"); at != std::string::npos; at = text.find("```\nUsage: mocap-", at + 1)) {
      const size_t start = at + 4, end = text.find("```", start);
      const std::string block = text.substr(start, end - start);
      const std::string prog = block.substr(7, block.find_first_of(" \n", 7) - 7);
      std::string path;
      for (const auto& b : bins)
        if (Name(b) == prog) path = b;
      if (path.empty() && prog.rfind("mocap-bench-", 0) == 0) continue;  // a bench not built (MOCAP_BUILD_BENCHMARKS=OFF)
      ASSERT_FALSE(path.empty()) << md << ": " << prog;
      EXPECT_EQ(block, Exec(path, "--help").out) << md << ": the help of " << prog
                                                 << " differs: run scripts/update-help-docs.py";
      ++blocks;
    }
  }
  EXPECT_GE(blocks, 4);
}

}  // namespace
