// The start's heading average and a field that differs from place to place (mag_start_time): a
// sensor stands, then turns while the field around it points 25 deg elsewhere with the same
// magnitude and dip (nothing the disturbance test can see, as near a steel floor). The average
// that ends at the first motion keeps the heading; one that runs on follows the wrong field.
#include <gtest/gtest.h>

#include <cmath>

#include "mocap/fusion/attitude_estimator.h"

namespace mocap::fusion {
namespace {

constexpr double kDeg = M_PI / 180;

// Heading error after: 2 s standing in the true field, 3 s turning (+-60 deg about the vertical)
// in a field turned by `distortion_deg`, at 100 Hz. `still_first` false: it turns from the start.
double HeadingErrorDeg(double mag_start_time, double distortion_deg, bool still_first = true) {
  AttitudeParams p;
  p.mag_start_time = mag_start_time;
  AttitudeEstimator f(p);
  const double dip = 65 * kDeg;
  const Vec3 B{50 * std::cos(dip), 0, 50 * std::sin(dip)};  // NED, uT
  const Vec3 fN{0, 0, -9.81};                                 // specific force at rest, NED
  const double dt = 0.01;
  const double t_move = still_first ? 2.0 : 0.0;
  double err = 0;
  for (int i = 0; i <= 500; ++i) {
    const double t = i * dt;
    const double tm = t - t_move;
    const bool moving = tm >= 0 && tm <= 3.0;
    const double w = 2 * M_PI / 3.0;
    auto psi_at = [&](double x) { return x >= 0 && x <= 3.0 ? 60 * kDeg * std::sin(w * x) : 0.0; };
    const double psi = psi_at(tm);
    const double rate = i == 0 ? 0.0 : (psi - psi_at(tm - dt)) / dt;  // the interval's mean rate: exact
    const Quat q = FromAxisAngle({0, 0, 1}, psi);
    const Vec3 field = moving ? Rotate(FromAxisAngle({0, 0, 1}, distortion_deg * kDeg), B) : B;
    f.Update({0, 0, rate}, RotateInverse(q, fN), RotateInverse(q, field), i == 0 ? 0.0 : dt);
    if (moving) {
      const Quat d = Canonical(Normalized(f.OrientationNed() * Conj(q)));
      err = std::max(err, std::fabs(2 * std::atan2(d.z, d.w)) / kDeg);
    }
  }
  return err;
}

TEST(HeadingStart, TheStartAverageEndsAtTheFirstMotion) {
  const double ends = HeadingErrorDeg(1.0, 25), runs_on = HeadingErrorDeg(0.0, 25);
  std::printf("heading error while turning in a field turned by 25 deg: %.2f deg (average ends at the motion), "
              "%.2f deg (runs on for tau_mag)\n", ends, runs_on);
  EXPECT_LT(ends, 6.0);      // tau_mag = 16 s for 3 s: 25 * (1 - exp(-3/16)) = 4.3 deg at most
  EXPECT_GT(runs_on, 12.0);  // the mean of 2 s of true and 3 s of turned field
}

TEST(HeadingStart, AUniformFieldAndAStartInMotionAreUnaffected) {
  std::printf("uniform field: %.3f deg standing first, %.3f deg turning from the start (%.3f without the change)\n",
              HeadingErrorDeg(1.0, 0), HeadingErrorDeg(1.0, 0, false), HeadingErrorDeg(0.0, 0, false));
  EXPECT_LT(HeadingErrorDeg(1.0, 0), 0.3);
  EXPECT_LT(HeadingErrorDeg(1.0, 0, false), 0.3);
  EXPECT_LT(HeadingErrorDeg(0.0, 0, false), 0.3);
}

TEST(HeadingStart, IsValidated) {
  AttitudeParams p;
  p.mag_start_time = -1;
  EXPECT_THROW(AttitudeEstimator{p}, std::invalid_argument);
}

}  // namespace
}  // namespace mocap::fusion
