// The device clock mapping and the asynchronous magnetometer (mocap::sensor, pure).
#include "mocap/sensor/device_clock.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace mocap::sensor {
namespace {

// A device at 100 Hz whose crystal runs 80 ppm fast, 1e12 us off the host, received with a delay of
// 1-3 ms and, one sample in 20, a burst of 50-200 ms (USB, Wi-Fi): the mapped time is within 0.25 ms of
// the true acquisition time plus the smallest delay after 5 s, monotonic, and the drift is found.
TEST(DeviceClock, OffsetAndDriftFromTheLowerEnvelopeOfDelays) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  DeviceClock c;
  const int64_t host0 = 1797000000000000;
  int64_t last = 0;
  double worst = 0;
  for (int i = 0; i < 6000; ++i) {
    const int64_t truth = host0 + i * 10000;                    // true acquisition time, host clock
    const int64_t device = static_cast<int64_t>(1e12 + (truth - host0) * (1 + 80e-6));
    double delay = 1000 + 2000 * u(rng);
    if (u(rng) < 0.05) delay += 50000 + 150000 * u(rng);
    const int64_t out = c.Update(device, truth + static_cast<int64_t>(delay));
    if (i > 0) {
      EXPECT_GT(out, last) << i;
    }
    last = out;
    if (i >= 500) worst = std::max(worst, std::fabs(static_cast<double>(out - truth - 1000)));
  }
  // The smallest delay (1 ms) cannot be told from the offset: the mapping sits on it, within 0.25 ms.
  EXPECT_LT(worst, 250) << "us";
  EXPECT_NEAR(c.drift_ppm(), -80, 5);  // host per device: 1/(1+80e-6) - 1
  EXPECT_EQ(c.jumps(), 0);
}

// A device that reboots (its clock starts again at 0) or whose clock steps by 10 s: counted as a
// jump, and the mapping is right again within a second.
TEST(DeviceClock, JumpsStartTheEstimateAgain) {
  DeviceClock c;
  const int64_t host0 = 1797000000000000;
  double worst_after = 0;
  for (int i = 0; i < 3000; ++i) {
    const int64_t truth = host0 + i * 10000;
    int64_t device = 5000000 + i * 10000;
    if (i >= 1000) device = (i - 1000) * 10000;          // reboot at 10 s
    if (i >= 2000) device = 10000000 + (i - 1000) * 10000;  // a 10 s step at 20 s
    const int64_t out = c.Update(device, truth + 2000);
    if ((i > 1100 && i < 2000) || i > 2100) worst_after = std::max(worst_after, std::fabs(static_cast<double>(out - truth)));
  }
  EXPECT_EQ(c.jumps(), 2);
  EXPECT_LT(worst_after, 2500);
}

// Interpolation between the magnetometer samples that bracket an inertial sample.
TEST(MagResampler, InterpolatesBetweenBracketingSamples) {
  MagResampler r;
  for (int i = 0; i <= 100; ++i) r.AddInertial(i * 10000, {0, 0, 0}, {0, 0, -9.81});
  for (int k = 0; k <= 20; ++k) r.AddMag(k * 50000 + 7000, {static_cast<double>(k), 2.0 * k, 1});
  const auto out = r.Take(1100000, true);
  ASSERT_EQ(out.size(), 101u);
  for (const auto& o : out) {
    if (o.t_us < 7000) {
      EXPECT_TRUE(std::isnan(o.mag.x)) << o.t_us;  // before the first field: none
      continue;
    }
    const double k = (o.t_us - 7000) / 50000.0;
    EXPECT_TRUE(o.mag_interpolated);
    EXPECT_NEAR(o.mag.x, k, 1e-9) << o.t_us;
    EXPECT_NEAR(o.mag.y, 2 * k, 1e-9);
  }
}

// Live: an inertial sample waits at most max_latency for the next field; then the last field is
// carried to its time by the gyro (a world-fixed field seen from a turning sensor), and past
// max_age there is none.
TEST(MagResampler, CarriesTheLastFieldWithTheGyroAndDropsAStaleOne) {
  MagResampler::Params p;
  p.max_latency_us = 30000;
  p.max_age_us = 200000;
  MagResampler r(p);
  const double w = 2.0;  // rad/s about the sensor's z
  const Vec3 field_world{20, 0, 45};
  auto field_at = [&](double t) { return RotateInverse(FromAxisAngle({0, 0, 1}, w * t), field_world); };
  r.AddMag(0, field_at(0));
  std::vector<MagResampler::Out> got;
  for (int i = 1; i <= 40; ++i) {  // 400 ms of inertial samples, no new field
    r.AddInertial(i * 10000, {0, 0, w}, {0, 0, -9.81});
    for (const auto& o : r.Take(i * 10000)) got.push_back(o);
  }
  ASSERT_GE(got.size(), 35u);
  for (const auto& o : got) {
    if (o.t_us <= 200000) {
      ASSERT_TRUE(o.mag_carried) << o.t_us;
      const Vec3 truth = field_at(1e-6 * o.t_us);
      EXPECT_LT(Norm(o.mag - truth), 1e-3 * Norm(truth)) << o.t_us;
    } else {
      EXPECT_TRUE(std::isnan(o.mag.x)) << o.t_us;  // older than max_age: not used
    }
  }
  EXPECT_GT(r.without_mag(), 0);
  // Out-of-order or repeated fields are not taken as new.
  r.AddMag(0, {1, 1, 1});
  r.AddMag(-5, {1, 1, 1});
  r.AddInertial(410000, {0, 0, 0}, {0, 0, -9.81});
  const auto last = r.Take(500000);  // (with the three the loop left waiting)
  ASSERT_EQ(last.size(), 4u);
  EXPECT_EQ(last.back().t_us, 410000);
  EXPECT_TRUE(std::isnan(last.back().mag.x));
}

}  // namespace
}  // namespace mocap::sensor
