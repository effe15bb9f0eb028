// The end-to-end demo at small scale: mocap-demo with three wearers (two walking, one running)
// runs every daemon as a real process over real multicast inside the private network namespace it
// makes for itself; the summary must show nothing lost, postures close to the ground truth, and
// every process ending cleanly; the MP4 and PNG must exist.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <regex>
#include <string>

#include "mocap/io/line_reader.h"
#include "mocap/ops/supervisor.h"

namespace {

double JsonNumber(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": ([-0-9.e+]+)"))) return NAN;
  return std::stod(m[1]);
}

off_t FileSize(const std::string& p) {
  struct stat st{};
  return stat(p.c_str(), &st) == 0 ? st.st_size : -1;
}

}  // namespace

TEST(MocapDemo, ThreeWearersOverMulticastNothingLostAccurateCleanExit) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for the private network namespace";
  char t[] = "/tmp/mocap_demo_XXXXXX";
  const std::string dir = mkdtemp(t);
  std::string out;
  const int rc = mocap::ops::RunCapture(
      {std::string(MOCAP_BIN_DIR) + "/mocap-demo", "--wearers", "3", "--duration", "12", "--out", dir}, &out, 200);
  ASSERT_EQ(rc, 0) << out;
  const std::string json = mocap::io::ReadFile(dir + "/summary.json");
  const double published = JsonNumber(json, "samples_published"), received = JsonNumber(json, "samples_received");
  // 45 sensors at 100 Hz for the 12 s of tracking: how many the daemons publish depends on how
  // soon a loaded machine starts them (under the sanitizers 52732 of 52920), so only that they
  // ran; what must be exact is below: everything published was received, nothing lost.
  EXPECT_GE(published, 45 * 100 * 12 * 0.5) << json;
  EXPECT_EQ(received, published) << json;
  EXPECT_EQ(JsonNumber(json, "messages_lost"), 0) << json;
  EXPECT_EQ(JsonNumber(json, "sequence_gaps"), 0) << json;
  // Accuracy while walking and running (measured 3.2 deg / 1.5 cm on this machine class; the
  // run's take-off transient dominates, see issue 4). Bounds with margin, not the targets.
  EXPECT_LT(JsonNumber(json, "segment_rmse_deg"), 2.0) << json;  // measured 0.72 (20 s run)
  EXPECT_LT(JsonNumber(json, "joint_error_cm"), 1.0) << json;  // measured 0.34
  EXPECT_LT(JsonNumber(json, "root_error_m"), 1.5) << json;
  EXPECT_GT(JsonNumber(json, "latency_p50_ms"), 0) << json;
  EXPECT_NE(json.find("\"clean_exit\": true"), std::string::npos) << json;
  EXPECT_EQ(JsonNumber(json, "restarts"), 0) << json;
  EXPECT_GT(FileSize(dir + "/demo.mp4"), 10000);
  EXPECT_GT(FileSize(dir + "/demo.png"), 10000);
  EXPECT_GT(FileSize(dir + "/demo_map.png"), 10000);
  EXPECT_GT(FileSize(dir + "/site.conf"), 100);
}
