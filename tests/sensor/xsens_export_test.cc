// Xsens MT Manager exports: the real test files of OpenSim's Xsens reader (tests/data/xsens,
// Apache-2.0), several MT Manager versions and every delimiter.
#include "mocap/sensor/xsens_export.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace mocap::sensor {
namespace {

XsensExport Load(const std::string& file) {
  const std::string path = std::string(MOCAP_TEST_DATA_DIR) + "/xsens/" + file;
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return ParseXsensExport(s.str(), path);
}

double AngleDeg(Quat a, Quat b) { return AngleBetween(a, b) * 180 / M_PI; }

TEST(XsensExport, EveryDelimiterGivesTheSameSamples) {
  const auto tab = Load("MT2022_ACC_GYRO_ROT_ALL_TAB_NAN_00B42D4B.txt");
  const auto comma = Load("MT2022_ACC_GYRO_ROT_MAT_COMMA_00B42D4B.txt");
  const auto semi = Load("MT2022_ACC_GYRO_ROT_MAT_SEMICOLON_00B42D4B.txt");
  const auto space = Load("MT2022_ACC_GYRO_ROT_MAT_SPACE_00B42D4B.txt");
  EXPECT_EQ(comma.device_id, "00B42D4B");
  EXPECT_EQ(comma.frame, "ENU");
  ASSERT_EQ(comma.samples.size(), 5u);
  ASSERT_EQ(semi.samples.size(), 5u);
  ASSERT_EQ(space.samples.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(comma.samples[i].packet, 51400 + static_cast<int64_t>(i));
    EXPECT_EQ(semi.samples[i].accel.x, comma.samples[i].accel.x);
    EXPECT_EQ(space.samples[i].gyro.z, comma.samples[i].gyro.z);
    EXPECT_EQ(space.samples[i].t_us, comma.samples[i].t_us);
    ASSERT_TRUE(comma.samples[i].q_es);
  }
  EXPECT_DOUBLE_EQ(comma.samples[0].accel.x, 0.074225);
  EXPECT_DOUBLE_EQ(comma.samples[0].accel.z, 9.922524);
  // The tab file's first row has a NaN accelerometer cell: malformed, counted; the quaternion
  // columns and the comma file's rotation matrix are the same orientation (so Mat[i][j] is row i).
  EXPECT_EQ(tab.rows_malformed, 1);
  ASSERT_EQ(tab.samples.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    ASSERT_TRUE(tab.samples[i].q_es);
    EXPECT_EQ(tab.samples[i].packet, comma.samples[i + 1].packet);
    EXPECT_LT(AngleDeg(*tab.samples[i].q_es, *comma.samples[i + 1].q_es), 0.01) << i;
  }
  // No SampleTimeFine values and no Update Rate line: time from the counter at the default 100 Hz.
  EXPECT_EQ(comma.samples[1].t_us - comma.samples[0].t_us, 10000);
}

TEST(XsensExport, OlderVersionsMagnetometerAndEuler) {
  const auto mt46 = Load("MT46_01-000_00B42D4D.txt");
  EXPECT_EQ(mt46.device_id, "00B42D4D");
  EXPECT_DOUBLE_EQ(mt46.rate_hz, 100.0);
  ASSERT_EQ(mt46.samples.size(), 5u);
  EXPECT_TRUE(mt46.has_orientation);
  EXPECT_FALSE(mt46.has_mag);
  EXPECT_TRUE(std::isnan(mt46.samples[0].mag.x));
  EXPECT_NEAR(Norm(mt46.samples[0].accel), 9.81, 0.1);  // at rest
  const auto mag = Load("MT_01200454_000-000_00B40DE4.txt");
  EXPECT_EQ(mag.device_id, "00B40DE4");
  EXPECT_TRUE(mag.has_mag);
  ASSERT_FALSE(mag.samples.empty());
  for (const auto& s : mag.samples) EXPECT_NEAR(Norm(s.mag), 0.95, 0.1);  // normalised a.u.
  const auto euler = Load("MT2022_ACC_GYRO_ROT_EULER_TAB_00B42D4F.txt");
  ASSERT_FALSE(euler.samples.empty());
  ASSERT_TRUE(euler.samples[0].q_es);
  // Roll -0.254, pitch 0.211, yaw -137.485 deg (ZYX).
  const EulerZYX e = ToEulerZYX(*euler.samples[0].q_es);
  EXPECT_NEAR(e.yaw * 180 / M_PI, -137.485101, 1e-6);
  EXPECT_NEAR(e.roll * 180 / M_PI, -0.254385, 1e-6);
  const auto old = Load("test1_00B421E6.txt");
  EXPECT_EQ(old.samples.size(), 3u);
}

TEST(XsensExport, CounterWrapLossAndBadFiles) {
  const std::string text =
      "// Update Rate: 60.0Hz\nPacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n"
      "65534\t4294967000\t0\t0\t9.8\t0\t0\t0\n"
      "65535\t4294967166\t0\t0\t9.8\t0\t0\t0\n"
      "00000\t36\t0\t0\t9.8\t0\t0\t0\n"
      "00002\t369\t0\t0\t9.8\t0\t0\t0\n"
      "garbage\n"
      "00003\t536\t0\tx\t9.8\t0\t0\t0\n";
  const auto x = ParseXsensExport(text, "trial_00B42D4B.txt");
  EXPECT_DOUBLE_EQ(x.rate_hz, 60.0);
  ASSERT_EQ(x.samples.size(), 4u);
  EXPECT_EQ(x.samples[2].packet, 65536);
  EXPECT_EQ(x.samples[3].packet, 65538);
  EXPECT_EQ(x.packets_lost, 1);
  EXPECT_EQ(x.rows_malformed, 2);
  EXPECT_EQ(x.samples[2].t_us - x.samples[1].t_us, (4294967296 + 36 - 4294967166) * 100);  // wrapped
  try {
    ParseXsensExport("// x\nt,ax,ay\n1,2,3\n", "x.txt");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("x.txt:2: not an Xsens export"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mocap::sensor
