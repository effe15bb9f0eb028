#include "mocap/common/quat.h"

#include <gtest/gtest.h>

#include <random>

namespace mocap {
namespace {

constexpr double kDeg = M_PI / 180.0;
// 64 * eps: allows ~6 of the 53 mantissa bits to be lost over a handful of products.
constexpr double kTol = 64 * 2.2e-16;

Quat RandomQuat(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return Normalized(Quat{n(rng), n(rng), n(rng), n(rng)});
}

TEST(Quat, RotateMatchesSandwichProduct) {
  std::mt19937 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Quat q = RandomQuat(rng);
    const Vec3 v{0.3, -1.2, 2.0};
    const Quat p = q * Quat{0, v.x, v.y, v.z} * Conj(q);
    const Vec3 r = Rotate(q, v);
    EXPECT_NEAR(r.x, p.x, 1e-14);
    EXPECT_NEAR(r.y, p.y, 1e-14);
    EXPECT_NEAR(r.z, p.z, 1e-14);
    const Vec3 back = RotateInverse(q, r);
    EXPECT_NEAR(back.x, v.x, 1e-14);
  }
}

TEST(Quat, MatrixRoundTripIncludingHalfTurns) {
  std::mt19937 rng(2);
  std::vector<Quat> qs = {Quat::Identity(), FromAxisAngle({1, 0, 0}, M_PI), FromAxisAngle({0, 1, 0}, M_PI),
                          FromAxisAngle({0, 0, 1}, M_PI), FromAxisAngle({1, 1, 0}, M_PI)};
  for (int i = 0; i < 200; ++i) qs.push_back(RandomQuat(rng));
  for (const Quat& q : qs) {
    const Quat r = FromRotationMatrix(ToRotationMatrix(q));
    EXPECT_LT(AngleBetween(q, r), 1e-7) << q.w << " " << q.x;  // q == -q accepted by AngleBetween
    EXPECT_NEAR(Norm(r), 1.0, kTol);
  }
}

TEST(Quat, EulerRoundTripAndPitchNinety) {
  for (double yaw : {-170.0, -30.0, 0.0, 45.0, 179.0})
    for (double pitch : {-90.0, -89.999, -45.0, 0.0, 30.0, 89.999, 90.0})
      for (double roll : {-120.0, 0.0, 10.0}) {
        const Quat q = FromEulerZYX({yaw * kDeg, pitch * kDeg, roll * kDeg});
        const EulerZYX e = ToEulerZYX(q);
        // Same rotation (at +-90 pitch yaw and roll are not unique; compare rotations).
        EXPECT_LT(AngleBetween(FromEulerZYX(e), q), 1e-6) << yaw << " " << pitch << " " << roll;
        EXPECT_NEAR(e.pitch, pitch * kDeg, 1e-6);
      }
}

TEST(Quat, ExpLogRoundTripAndSeriesBoundary) {
  // Either side of the series/trig switch (|r| = 0.1) and at 0 and pi.
  for (double a : {0.0, 1e-9, 1e-4, 0.0999999, 0.1, 0.1000001, 1.0, 3.0, M_PI - 1e-9}) {
    const Vec3 r = a * Normalized(Vec3{1, -2, 0.5});
    const Quat q = FromRotationVector(r);
    EXPECT_NEAR(Norm(q), 1.0, kTol) << a;
    EXPECT_NEAR(q.w, std::cos(a / 2), 1e-15) << a;
    const Vec3 back = ToRotationVector(q);
    EXPECT_NEAR(Norm(back - r), 0.0, 1e-9) << a;
  }
}

TEST(Quat, FromTwoVectorsAndSlerp) {
  const Vec3 a = Normalized(Vec3{1, 2, 3}), b = Normalized(Vec3{-2, 0.5, 1});
  const Quat q = FromTwoVectors(a, b);
  EXPECT_NEAR(Norm(Rotate(q, a) - b), 0.0, 1e-14);
  const Quat anti = FromTwoVectors(a, -a);
  EXPECT_NEAR(Norm(Rotate(anti, a) + a), 0.0, 1e-12);
  const Quat p = FromAxisAngle({0, 0, 1}, 1.0);
  const Quat h = Slerp(Quat::Identity(), p, 0.5);
  EXPECT_NEAR(Angle(h), 0.5, 1e-14);
  EXPECT_NEAR(AngleBetween(Slerp(Quat::Identity(), -1.0 * p, 0.5), h), 0.0, 1e-7);  // shorter arc
}

}  // namespace
}  // namespace mocap
