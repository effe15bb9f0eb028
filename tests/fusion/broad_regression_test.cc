// Regression on a real recording: BROAD trial 36 (magnet attached 5 cm from the IMU for ~90 s),
// scored with BROAD's metric. The bounds are the figures measured when the defaults were set
// (mocap-filter-eval 36) plus a margin; they fail if a change makes the filter clearly worse.
#include <gtest/gtest.h>

#include "mocap/common/csv.h"
#include "mocap/fusion/attitude_estimator.h"
#include "mocap/fusion/orientation_error.h"
#include "mocap/io/line_reader.h"

namespace mocap::fusion {
namespace {

constexpr double kRad2Deg = 180.0 / M_PI;

struct Scores {
  ErrorRmse r9, r6;
  double rest_fraction_in_initial_rest = 0;
  int initial_rest_samples = 0;
};

Scores Score() {
  const std::string dir = MOCAP_TEST_DATA_DIR "/broad/36_disturbed_attached_magnet_5cm";
  io::LineReader imu(dir + ".csv.gz"), truth(dir + ".truth.csv.gz");
  std::string a, b, err;
  imu.Next(&a);
  truth.Next(&b);
  AttitudeParams p;
  p.frame = EarthFrame::kEnu;
  AttitudeEstimator f9(p), f6(p);
  std::vector<OrientationError> e9, e6;
  std::vector<bool> use;
  Scores s;
  double v[10], w[6], t_prev = 0;
  bool first = true;
  while (imu.Next(&a) && truth.Next(&b)) {
    EXPECT_TRUE(csv::ParseNumbers(a, 10, v, &err)) << err;
    EXPECT_TRUE(csv::ParseNumbers(b, 6, w, &err)) << err;
    const double dt = first ? 0.0 : v[0] - t_prev;
    first = false;
    t_prev = v[0];
    f9.Update({v[1], v[2], v[3]}, {v[4], v[5], v[6]}, {v[7], v[8], v[9]}, dt);
    f6.Update({v[1], v[2], v[3]}, {v[4], v[5], v[6]}, {NAN, NAN, NAN}, dt);
    const Quat ref{w[1], w[2], w[3], w[4]};
    e9.push_back(ComputeOrientationError(f9.Orientation(), ref));
    e6.push_back(ComputeOrientationError(f6.Orientation(), ref));
    use.push_back(w[5] != 0);
    // The board lies still for the first 43 s; rest must be detected in most of it (after 5 s; 91%
    // when the defaults were set: the rest thresholds are tight on purpose).
    if (v[0] > 5 && v[0] < 40) {
      ++s.initial_rest_samples;
      s.rest_fraction_in_initial_rest += f9.rest();
    }
  }
  s.r9 = Rmse(e9, use);
  s.r6 = Rmse(e6, use);
  s.rest_fraction_in_initial_rest /= std::max(1, s.initial_rest_samples);
  return s;
}

TEST(BroadRegression, Trial36AttachedMagnet) {
  const Scores s = Score();
  ASSERT_GT(s.r9.samples, 20000);
  const double tot9 = s.r9.total * kRad2Deg, inc9 = s.r9.inclination * kRad2Deg,
               inc6 = s.r6.inclination * kRad2Deg;
  std::printf("trial 36: 9D total %.3f incl %.3f deg, 6D incl %.3f deg\n", tot9, inc9, inc6);
  EXPECT_LT(tot9, TRIAL36_TOTAL_9D + 0.3);
  EXPECT_LT(inc9, TRIAL36_INCL_9D + 0.1);
  EXPECT_LT(inc6, TRIAL36_INCL_6D + 0.1);
  EXPECT_GT(s.rest_fraction_in_initial_rest, 0.85);
}

}  // namespace
}  // namespace mocap::fusion
