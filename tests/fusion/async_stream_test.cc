// A real sample stream (jittered sample times, gaps, a 20 Hz magnetometer with its own timestamps)
// through MagResampler into the estimator fuses as well as a clean 100 Hz stream, within a stated
// bound: RMSE at most 0.5 deg above the clean run's.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "marg_test_signals.h"
#include "mocap/fusion/attitude_estimator.h"
#include "mocap/sensor/device_clock.h"

namespace mocap::fusion {
namespace {

using testing::AngleDeg;

double Rmse(const std::vector<double>& e) {
  double s = 0;
  for (double x : e) s += x * x;
  return std::sqrt(s / static_cast<double>(e.size()));
}

TEST(AsyncStream, JitterGapsAndA20HzMagnetometerFuseAsWellAsACleanStream) {
  const auto tr = testing::ConstantRate(FromEulerZYX({0.2, 0.1, 0.3}), {1, 0.5, 1}, 0.8);
  testing::Noise noise;
  noise.gyr_sigma = 0.1 * testing::kDeg;
  noise.acc_sigma = 0.02;
  noise.mag_sigma = 0.3;
  noise.seed = 11;
  const auto fine = testing::Generate(tr, 0, 60, 1000, noise);  // 1 kHz: the stream is cut from it
  // Clean: every 10th (100 Hz), the magnetometer with every sample.
  AttitudeEstimator clean;
  std::vector<double> e_clean;
  for (size_t i = 0; i < fine.size(); i += 10) {
    clean.Update(fine[i].gyr, fine[i].acc, fine[i].mag, i ? 0.01 : 0.0);
    if (fine[i].t > 10) e_clean.push_back(AngleDeg(clean.OrientationNed(), fine[i].q_NB));
  }
  // Real: sample times jittered by +-2 ms, 5 % of the samples lost in runs of up to 30 (0.3 s),
  // the magnetometer at 20 Hz, 7 ms after the inertial grid, through the resampler (live).
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> jitter(-2, 2), run(1, 30);
  std::uniform_real_distribution<double> u(0, 1);
  sensor::MagResampler res;
  AttitudeEstimator real;
  std::vector<double> e_real;
  int64_t last_t = -1;
  size_t lost = 0, used = 0;
  auto consume = [&](const std::vector<sensor::MagResampler::Out>& out) {
    for (const auto& o : out) {
      const double dt = last_t < 0 ? 0.0 : 1e-6 * static_cast<double>(o.t_us - last_t);
      real.Update(o.gyro, o.accel, o.mag, dt);
      last_t = o.t_us;
      const size_t k = static_cast<size_t>(std::llround(o.t_us / 1000.0));
      if (fine[k].t > 10) e_real.push_back(AngleDeg(real.OrientationNed(), fine[k].q_NB));
      ++used;
    }
  };
  size_t next_mag = 7;
  for (size_t i = 0; i + 2 < fine.size(); i += 10) {
    if (i > 1000 && u(rng) < 0.05 / 15) {  // a gap of 1..30 samples: 5 % in all
      const int n = run(rng);
      i += 10 * static_cast<size_t>(n);
      lost += static_cast<size_t>(n);
      if (i + 2 >= fine.size()) break;
    }
    const size_t k = static_cast<size_t>(std::max<int>(0, static_cast<int>(i) + jitter(rng)));
    while (next_mag <= k) {
      res.AddMag(static_cast<int64_t>(next_mag) * 1000, fine[next_mag].mag);
      next_mag += 50;
    }
    // The rate at the sample time (a constant-rate rotation: also the mean over its interval).
    res.AddInertial(static_cast<int64_t>(k) * 1000, fine[k].gyr, fine[k].acc);
    consume(res.Take(static_cast<int64_t>(k) * 1000));
  }
  consume(res.Take(60000000, true));
  const double r_clean = Rmse(e_clean), r_real = Rmse(e_real);
  std::printf("clean RMSE %.3f deg; jitter+gaps+20 Hz mag %.3f deg (%zu samples used, %zu lost; mag "
              "interpolated %lld, carried %lld, none %lld)\n",
              r_clean, r_real, used, lost, static_cast<long long>(res.interpolated()),
              static_cast<long long>(res.carried()), static_cast<long long>(res.without_mag()));
  EXPECT_GT(lost, 100u);
  EXPECT_GT(res.carried(), 0);  // live: some samples did not wait for the next field
  EXPECT_LT(r_real, r_clean + 0.5);
}

}  // namespace
}  // namespace mocap::fusion
