// mocap's estimator on the real x-IMU3 lower-body recording (tests/data/xio_lower_body, MIT),
// against each device's on-board AHRS (a second opinion, not truth): after one constant alignment
// per device (the two earth frames differ: the AHRS's NWU and ours NED, each with its own north),
// taken in the standing start. Inclination agrees (measured 0.8-1.3 deg RMS, the left foot 4.9:
// asserted < 8). Heading: 1.5-8.9 deg RMS in total (mean 3.8), since the start's heading average
// ends at the first motion (AttitudeParams::mag_start_time); before, it ran on for tau_mag while
// the wearer walked through a field that differs from place to place and the shank and foot
// headings followed it (2-22 deg, mean 9.7). Which one is nearer the truth needs an optical
// reference; the recording's knees say ours now (mocap-gait-eval: knee axial rotation RMS 8.4 / 6.6
// deg, posed from the devices' AHRS 5.6 / 7.8; 15.1 / 7.1 before).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "mocap/fusion/attitude_estimator.h"
#include "mocap/io/line_reader.h"
#include "mocap/sensor/xio_recording.h"

namespace mocap::fusion {
namespace {

TEST(XioRecording, OurEstimatorAgreesWithTheOnBoardAhrs) {
  const std::string root = std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body/";
  double worst_rms = 0, sum_rms = 0;
  for (const char* device : {"pelvis 64F0EDBF (UDP)", "Left Upper Leg 64F61CC4 (UDP)", "Left Lower Leg 64F61CB3 (UDP)",
                             "Left Foot 64F0EBCE (UDP)", "Right Upper Leg 64F61C2E (UDP)", "Right Lower Leg 64F61B2A (UDP)",
                             "Right Foot 64F619FB (UDP)"}) {
    const std::string dir = root + device;
    const sensor::XioRecording r = sensor::ParseXioRecording(io::ReadFile(dir + "/Inertial.csv.gz"),
                                                             io::ReadFile(dir + "/Magnetometer.csv.gz"),
                                                             io::ReadFile(dir + "/Quaternion.csv.gz"), dir);
    AttitudeEstimator f;
    std::vector<Quat> ours, ahrs;
    int64_t last = -1;
    for (const auto& s : r.samples) {
      f.Update(s.gyro, s.accel, s.mag, last < 0 ? 0.0 : 1e-6 * static_cast<double>(s.t_us - last));
      last = s.t_us;
      ours.push_back(f.OrientationNed());
      ahrs.push_back(*s.q_ahrs);
    }
    // One constant alignment: ours = C * ahrs, C from the standing start (samples 40..80, ~1 s
    // after the filters settled).
    const Quat C = Normalized(ours[60] * Conj(ahrs[60]));
    double sum = 0, sum_incl = 0, worst = 0;
    size_t n = 0;
    for (size_t i = 60; i < ours.size(); ++i) {
      // The difference in our earth frame (NED), split into heading (about the vertical) and
      // inclination (the rest).
      const Quat d = Canonical(Normalized(ours[i] * Conj(C * ahrs[i])));
      const double e = 2 * std::acos(std::min(1.0, d.w)) * 180 / M_PI;
      const double incl = 2 * std::acos(std::min(1.0, std::sqrt(d.w * d.w + d.z * d.z))) * 180 / M_PI;
      sum += e * e;
      sum_incl += incl * incl;
      worst = std::max(worst, e);
      ++n;
    }
    const double rms = std::sqrt(sum / static_cast<double>(n)), rms_incl = std::sqrt(sum_incl / static_cast<double>(n));
    std::printf("%-32s %zu samples: RMS %.2f deg (inclination %.2f), max %.2f deg from the on-board AHRS\n", device,
                ours.size(), rms, rms_incl, worst);
    worst_rms = std::max(worst_rms, rms);
    sum_rms += rms;
    EXPECT_LT(rms, 12.0) << device;
    EXPECT_LT(rms_incl, 8.0) << device;
  }
  std::printf("worst RMS %.2f deg, mean %.2f\n", worst_rms, sum_rms / 7);
  EXPECT_LT(sum_rms / 7, 5.0);
}

}  // namespace
}  // namespace mocap::fusion
