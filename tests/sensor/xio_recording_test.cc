// x-IMU3 GUI recordings: the real lower-body recording (tests/data/xio_lower_body, MIT), seven
// devices with a 50 Hz inertial stream, a 20 Hz magnetometer on its own timestamps and the on-board
// AHRS quaternion.
#include "mocap/sensor/xio_recording.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "mocap/io/line_reader.h"

namespace mocap::sensor {
namespace {

XioRecording Load(const std::string& device) {
  const std::string dir = std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body/" + device;
  return ParseXioRecording(io::ReadFile(dir + "/Inertial.csv.gz"), io::ReadFile(dir + "/Magnetometer.csv.gz"),
                           io::ReadFile(dir + "/Quaternion.csv.gz"), dir);
}

TEST(XioRecording, TheRealLowerBodyRecordingReadsWithItsMagnetometerResampled) {
  struct Expect {
    const char* device;
    size_t inertial, mag;
  };
  // Row counts of the recording's README (summary.json).
  for (const Expect& e : {Expect{"pelvis 64F0EDBF (UDP)", 900, 368}, Expect{"Left Foot 64F0EBCE (UDP)", 921, 371},
                          Expect{"Right Lower Leg 64F61B2A (UDP)", 920, 377}}) {
    SCOPED_TRACE(e.device);
    const XioRecording r = Load(e.device);
    ASSERT_EQ(r.samples.size(), e.inertial);
    EXPECT_EQ(r.mag_samples, static_cast<int64_t>(e.mag));
    EXPECT_EQ(r.rows_malformed, 0);
    EXPECT_NEAR(r.inertial_rate_hz, 50, 1);
    EXPECT_NEAR(r.mag_rate_hz, 20, 1);
    EXPECT_GT(r.inertial_gaps, 0);  // the README lists 7-27 per device
    size_t with_mag = 0;
    for (const auto& s : r.samples) {
      ASSERT_TRUE(s.q_ahrs);
      with_mag += std::isfinite(s.mag.x);
    }
    EXPECT_GE(with_mag, r.samples.size() - 3);  // all but before the first / after the last field
    // At rest (the first samples): |accel| = g, and the AHRS turns it to up in its NWU frame and the
    // field to north and down (dip ~70 deg).
    const XioSample& s = r.samples[5];
    EXPECT_NEAR(Norm(s.accel), 9.81, 0.1);
    const Vec3 up = Rotate(*s.q_ahrs, s.accel) / Norm(s.accel);
    EXPECT_GT(up.z, 0.99);
    const Vec3 m = Rotate(*s.q_ahrs, s.mag);
    EXPECT_GT(m.x, 0.25);
    EXPECT_LT(m.z, -0.8);
    EXPECT_LT(std::fabs(m.y), 0.1);
    EXPECT_GT(Norm(s.gyro), 0);  // rad/s, small at rest
    EXPECT_LT(Norm(s.gyro), 0.1);
  }
}

TEST(XioRecording, BadFilesNameTheFileAndLine) {
  try {
    ParseXioRecording("t,gx\n1,2\n", "", "", "dev");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("dev/Inertial.csv:1: not an x-IMU3 GUI file"), std::string::npos) << e.what();
  }
  const std::string h = "Timestamp (us),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),"
                        "Accelerometer Y (g),Accelerometer Z (g)\n";
  const XioRecording r = ParseXioRecording(h + "100,0,0,0,0,0,1\n90,0,0,0,0,0,1\n200,x,0,0,0,0,1\n300,0,0,0,0,0,nan\n400,1,0,0,0,0,1\n",
                                           "", "", "dev");
  EXPECT_EQ(r.samples.size(), 2u);
  EXPECT_EQ(r.rows_malformed, 3);  // a time that goes back, a non-number, a NaN
  EXPECT_TRUE(std::isnan(r.samples[0].mag.x));  // no magnetometer file: 6D
  EXPECT_NEAR(r.samples[1].gyro.x, M_PI / 180, 1e-12);
  EXPECT_NEAR(r.samples[1].accel.z, 9.80665, 1e-12);
}

}  // namespace
}  // namespace mocap::sensor
