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

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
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
  EXPECT_EQ(Count(json, "\"reference_pose_captured\": true"), 3u) << json;  // every wearer captured
  EXPECT_GT(FileSize(dir + "/demo.mp4"), 10000);
  EXPECT_GT(FileSize(dir + "/demo.png"), 10000);
  EXPECT_GT(FileSize(dir + "/demo_map.png"), 10000);
  EXPECT_GT(FileSize(dir + "/site.conf"), 100);
}

// mocap-demo --field, the CI version of issue 16's field demo: three body computers, each a
// network namespace of its own, reach the base's mosquitto (TLS, credentials, ACL) over links
// that lose 10% of their packets each way; LCM authentication on; the broker restarts half-way;
// an intruder tries eight ways in; one wearer's radio goes silent for 10 s.
TEST(MocapDemo, FieldSiteThroughTheBrokerWithLossARestartAndAnIntruder) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for the network namespaces";
  char t[] = "/tmp/mocap_field_XXXXXX";
  const std::string dir = mkdtemp(t);
  std::string out;
  const int rc = mocap::ops::RunCapture({std::string(MOCAP_BIN_DIR) + "/mocap-demo", "--field", "--loss", "0.1", "--wearers", "3",
                                         "--duration", "28", "--outage", "10", "--out", dir, "--no-render"},
                                        &out, 300);
  ASSERT_EQ(rc, 0) << out;
  const std::string json = mocap::io::ReadFile(dir + "/summary.json");
  ASSERT_NE(json.find("\"field\": {"), std::string::npos) << json;
  EXPECT_EQ(JsonNumber(json, "link_loss"), 0.1) << json;
  EXPECT_EQ(JsonNumber(json, "broker_restarts"), 1) << json;
  // Postures flow again after the broker's return, every wearer's before the run ends. How soon
  // is a wall-clock figure, measured, not asserted (0.6-1.7 s alone, 3.4 s for the last wearer
  // with the suite running beside it, ~10 s with two busy loops beside it as well: the
  // connections' SYNs cross the 10% loss with a 1 s first retransmission).
  EXPECT_TRUE(std::isfinite(JsonNumber(json, "recovery_first_s"))) << json;
  EXPECT_TRUE(std::isfinite(JsonNumber(json, "recovery_s"))) << json;
  std::printf("broker back -> postures: first wearer %.2f s, every wearer %.2f s\n", JsonNumber(json, "recovery_first_s"),
              JsonNumber(json, "recovery_s"));
  // Every body published postures (3 x 100 Hz x ~12 s) and away from the restart the base
  // received at least as many as the link's own loss leaves (measured 0.99 at 10% loss).
  EXPECT_GT(JsonNumber(json, "postures_published"), 3 * 100 * 28 * 0.5) << json;
  EXPECT_GE(JsonNumber(json, "delivery_ratio_outside_outages"), 0.9) << json;
  // The silent link: the base said the wearer was stale, its body computer went on fusing (about
  // 1 000 postures in the 10 s), and its postures reached the base again after the link's return
  // (how soon is measured, not asserted: 0.004-1.6 s).
  EXPECT_NE(json.find("\"stale_reported\": true"), std::string::npos) << json;
  EXPECT_GT(JsonNumber(json, "postures_published_meanwhile"), 500) << json;
  EXPECT_TRUE(std::isfinite(JsonNumber(json, "resumed_s"))) << json;
  EXPECT_GT(JsonNumber(json, "latency_to_base_p50_ms"), 0) << json;
  // Eight attempts, every one refused (and each judged from what the receivers counted).
  size_t attempts = 0;
  for (size_t at = json.find("\"attempt\""); at != std::string::npos; at = json.find("\"attempt\"", at + 1)) ++attempts;
  EXPECT_EQ(attempts, 8u) << json;
  EXPECT_EQ(json.find("\"refused\": false"), std::string::npos) << json;
  EXPECT_GT(JsonNumber(json, "refused_by_body_bridges"), 0) << json;
  // The bodies' fusion, through the uplink: as accurate as on one machine (bounds with margin).
  EXPECT_LT(JsonNumber(json, "segment_rmse_deg"), 2.0) << json;
  EXPECT_LT(JsonNumber(json, "joint_error_cm"), 1.0) << json;
  EXPECT_EQ(JsonNumber(json, "messages_lost"), 0) << json;  // on each body computer, sensors -> fusion
  EXPECT_EQ(Count(json, "\"reference_pose_captured\": true"), 3u) << json;  // every wearer captured
  EXPECT_NE(json.find("\"clean_exit\": true"), std::string::npos) << json;
  EXPECT_GT(FileSize(dir + "/bodies/ann/demo.lcmlog"), 100000);
}
