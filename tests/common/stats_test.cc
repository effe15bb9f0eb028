// mocap/common/stats.h: the one percentile and the second difference every score uses.
#include <gtest/gtest.h>

#include <cmath>

#include "mocap/common/stats.h"

namespace mocap {
namespace {

TEST(Stats, PercentileByNearestRankAndInterpolated) {
  EXPECT_TRUE(std::isnan(Percentile({}, 0.5)));
  EXPECT_EQ(Percentile({5, 1, 3, 2, 4}, 0.5), 3);
  EXPECT_EQ(Percentile({5, 1, 3, 2, 4}, 1.0), 5);
  EXPECT_EQ(Percentile({5, 1, 3, 2, 4}, 0.0), 1);
  EXPECT_NEAR(InterpolatedPercentile({1, 2}, 0.25), 1.25, 1e-12);
}

TEST(Stats, SecondDifferenceIsWhatIsNotMotionHoweverTheInstantsFall) {
  // Even spacing: p0 - 2 p1 + p2.
  const Vec3 d = SecondDifference(0, {0, 0, 0}, 1, {1, 0.5, 0}, 2, {2, 0, 0});
  EXPECT_NEAR(d.x, 0, 1e-12);
  EXPECT_NEAR(d.y, -1, 1e-12);
  // Uniform motion at 3.6 m/s sampled unevenly (a skipped posture): no jitter, where the plain
  // second difference would read v dt = 3.6 cm.
  const double v = 3.6;
  const Vec3 u = SecondDifference(0, {0, 0, 0}, 0.01, {v * 0.01, 0, 0}, 0.03, {v * 0.03, 0, 0});
  EXPECT_NEAR(Norm(u), 0, 1e-12);
  const Vec3 plain = Vec3{0, 0, 0} - 2.0 * Vec3{v * 0.01, 0, 0} + Vec3{v * 0.03, 0, 0};
  EXPECT_NEAR(Norm(plain), 0.036, 1e-12);
  // A step of 1 cm in the middle reads 2 cm, as with even spacing.
  EXPECT_NEAR(Norm(SecondDifference(0, {0, 0, 0}, 0.01, {v * 0.01 + 0.01, 0, 0}, 0.03, {v * 0.03, 0, 0})), 0.02, 1e-12);
  // Instants that do not increase give nothing.
  EXPECT_EQ(Norm(SecondDifference(1, {0, 0, 0}, 1, {1, 0, 0}, 1, {0, 0, 0})), 0);
}

}  // namespace
}  // namespace mocap
