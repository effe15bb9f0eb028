// mocap-calibrate on recorded sessions: a complete simulated session gives a good calibration file;
// a session where the board never shows +X up is refused with what to redo.
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "mocap/io/line_reader.h"
#include "mocap/sensor/calibration.h"
#include "mocap/sensor/line_protocol.h"
#include "mocap/sensor/motion.h"
#include "mocap/sensor/simulator.h"

namespace {

using namespace mocap;
using namespace mocap::sensor;

std::string Dir() {
  static std::string d = [] {
    char t[] = "/tmp/mocap_calibrate_test_XXXXXX";
    return std::string(mkdtemp(t));
  }();
  return d;
}

void WriteSession(const Motion& m, const std::string& path, uint64_t board) {
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(board);
  MargSimulator sim(m, cfg);
  std::ofstream f(path);
  f << kRawCsvHeader << "\n";
  for (long i = 0; i <= std::lround((m.duration() + 2) * 100); ++i) f << FormatRawCsvLine(sim.Sample(i / 100.0, 100)) << "\n";
}

std::pair<int, std::string> RunTool(const std::string& args) {
  const std::string out = Dir() + "/out.txt";
  const int st = std::system((std::string(MOCAP_CALIBRATE_BIN) + " " + args + " >" + out + " 2>&1").c_str());
  std::ifstream f(out);
  std::stringstream s;
  s << f.rdbuf();
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, s.str()};
}

TEST(MocapCalibrate, CompleteSessionFromAFileWritesAGoodCalibration) {
  const std::string csv = Dir() + "/session.csv", cal = Dir() + "/imu.cal";
  WriteSession(SegmentedMotion::CalibrationSession(), csv, 21);
  const auto [rc, out] = RunTool("-i " + csv + " -o " + cal + " --field-strength 50 --sensor-id imu-21");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find(">> Turn the sensor X-axis up, hold still."), std::string::npos) << out;
  EXPECT_NE(out.find("verdict = good"), std::string::npos) << out;
  EXPECT_NE(out.find("averaging"), std::string::npos) << out;  // progress bar
  const Calibration c = ParseCalibration(io::ReadFile(cal), cal);
  EXPECT_EQ(c.sensor_id, "imu-21");
  const ErrorModel e = ErrorModel::LowCostMems(21);
  EXPECT_LT(Norm(c.gyro.offset - e.gyro.offset), 0.001);
  EXPECT_NEAR(c.field_dip_deg, 65.0, 0.5);
}

TEST(MocapCalibrate, RefusesAFaceThatIsNeverShownAndSaysWhatToRedo) {
  const std::string csv = Dir() + "/flat.csv";
  SegmentedMotion flat(FromTwoVectors({0, 0, -1}, {0, 0, -1}), {{60.0, {}, false}});
  WriteSession(flat, csv, 22);
  const auto [rc, out] = RunTool("-i " + csv + " -o " + Dir() + "/never.cal --steps accel");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("the sensor shows -Z up"), std::string::npos) << out;
  EXPECT_NE(out.find("ended during step accel+X"), std::string::npos) << out;
  EXPECT_NE(out.find("Turn the sensor X-axis up"), std::string::npos) << out;
  EXPECT_EQ(RunTool("--steps nonsense").first, 2);
}

}  // namespace
