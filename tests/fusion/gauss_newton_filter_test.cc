// The seed paper's Gauss-Newton filter against analytic truth.
#include "mocap/fusion/gauss_newton_filter.h"

#include <gtest/gtest.h>

#include "marg_test_signals.h"

namespace mocap::fusion {
namespace {

using testing::AngleDeg;
using testing::kDeg;

GaussNewtonParams Params(GaussNewtonParams::Form form, double gain = 1.0, double rho = 1.0) {
  GaussNewtonParams p;
  p.form = form;
  p.gain = gain;
  p.rho = rho;
  return p;
}

TEST(GaussNewtonFilter, StationaryConvergesFromAWrongStartInEveryCubeAttitude) {
  // Start 20 deg off (set explicitly), stationary exact input: the Gauss-Newton correction pulls
  // the estimate to the true attitude. k = 4/s: after 10 s the error is 20 deg * e^-40 ~ 0.
  for (auto form : {GaussNewtonParams::Form::kReduced, GaussNewtonParams::Form::kFull}) {
    for (const Quat& q : testing::CubeRotations()) {
      GaussNewtonFilter f(Params(form, 4.0));
      f.SetReferenceField(Normalized(testing::EarthField()));
      f.SetOrientation(FromAxisAngle({1, 2, 3}, 20 * kDeg) * q);
      const auto s = testing::Generate(testing::Static(q), 0, 10, 100);
      for (const auto& x : s) f.Update(x.gyr, x.acc, x.mag, 0.01);
      EXPECT_LT(AngleDeg(f.OrientationNed(), q), 0.1);
    }
  }
}

TEST(GaussNewtonFilter, ConstantRateRotationIsTracked) {
  const auto tr = testing::ConstantRate(FromEulerZYX({0.3, -0.2, 0.1}), {0.5, 1, -1}, 90 * kDeg);
  const auto s = testing::Generate(tr, 0, 10, 200);
  GaussNewtonFilter f;
  double worst = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    f.Update(s[i].gyr, s[i].acc, s[i].mag, i ? 0.005 : 0.0);
    worst = std::max(worst, AngleDeg(f.OrientationNed(), s[i].q_NB));
  }
  EXPECT_LT(worst, 0.05);
}

TEST(GaussNewtonFilter, FullAndReducedStepsAgreeInTheTangentSpace) {
  // The full form's columns are the reduced form's (tangent) plus the radial direction q, and the
  // two are orthogonal, so the full step projected onto the tangent space is the reduced step.
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  GaussNewtonFilter full(Params(GaussNewtonParams::Form::kFull, 1, 0.7));
  GaussNewtonFilter red(Params(GaussNewtonParams::Form::kReduced, 1, 0.7));
  for (int i = 0; i < 100; ++i) {
    const Quat q = Normalized(Quat{n(rng), n(rng), n(rng), n(rng)});
    const Vec3 ref = Normalized(Vec3{n(rng), n(rng), n(rng)});
    full.SetReferenceField(ref);
    red.SetReferenceField(ref);
    const Vec3 h = Normalized(Vec3{n(rng), n(rng), n(rng)}), b = Normalized(Vec3{n(rng), n(rng), n(rng)});
    for (bool use_mag : {true, false}) {
      const Quat df = full.CorrectionStep(q, h, b, use_mag);
      const Quat dr = red.CorrectionStep(q, h, b, use_mag);
      const Quat tangent = df + (-Dot(df, q)) * q;
      EXPECT_NEAR(tangent.w, dr.w, 1e-9);
      EXPECT_NEAR(tangent.x, dr.x, 1e-9);
      EXPECT_NEAR(tangent.y, dr.y, 1e-9);
      EXPECT_NEAR(tangent.z, dr.z, 1e-9);
    }
  }
}

TEST(GaussNewtonFilter, FullAndReducedFormsTrackTheSameMotion) {
  const auto tr = testing::ConstantRate(FromEulerZYX({1.0, 0.5, 0.2}), {1, 0, 1}, 45 * kDeg);
  testing::Noise noise;
  noise.gyr_sigma = 0.2 * kDeg;
  noise.acc_sigma = 0.05;
  noise.mag_sigma = 0.5;
  const auto s = testing::Generate(tr, 0, 30, 100, noise);
  GaussNewtonFilter full(Params(GaussNewtonParams::Form::kFull));
  GaussNewtonFilter red(Params(GaussNewtonParams::Form::kReduced));
  double worst = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    full.Update(s[i].gyr, s[i].acc, s[i].mag, i ? 0.01 : 0.0);
    red.Update(s[i].gyr, s[i].acc, s[i].mag, i ? 0.01 : 0.0);
    worst = std::max(worst, AngleDeg(full.OrientationNed(), red.OrientationNed()));
  }
  EXPECT_LT(worst, 0.01);  // same steps to first order; only the normalisation differs
}

TEST(GaussNewtonFilter, RhoWeightsTheMagnetometerAsEquation20Predicts) {
  // The accelerometer says "true attitude"; the magnetometer says "rotated by phi about k", k
  // perpendicular to both vectors. The fixed point minimises |h-h(q)|^2 + rho^2 |b-b(q)|^2; for a
  // rotation theta about k that is 2-2cos(theta) + rho^2 (2-2cos(theta-phi)), minimal at
  // tan(theta) = rho^2 sin(phi) / (1 + rho^2 cos(phi)).
  const Vec3 n_N = Normalized(testing::EarthField(65));
  const Vec3 k = Normalized(Cross(Vec3{0, 0, 1}, n_N));  // east: perpendicular to down and the field
  const double phi = 10 * kDeg;
  for (double rho : {0.25, 0.5, 1.0, 2.0, 4.0}) {
    for (auto form : {GaussNewtonParams::Form::kReduced, GaussNewtonParams::Form::kFull}) {
      GaussNewtonFilter f(Params(form, 50.0, rho));
      f.SetReferenceField(n_N);
      f.SetOrientation(Quat::Identity());
      const Vec3 acc{0, 0, -testing::kG};                          // body = NED
      const Vec3 mag = RotateInverse(FromAxisAngle(k, phi), n_N);  // field of a body rotated by phi
      for (int i = 0; i < 2000; ++i) f.Update({0, 0, 0}, acc, mag, 0.01);
      const double expect = std::atan2(rho * rho * std::sin(phi), 1 + rho * rho * std::cos(phi));
      const Vec3 r = ToRotationVector(f.OrientationNed());
      EXPECT_NEAR(Dot(r, k), expect, 1e-6) << "rho " << rho;
      EXPECT_NEAR(Norm(r - Dot(r, k) * k), 0.0, 1e-6);
    }
  }
}

TEST(GaussNewtonFilter, GainIsAlphaEqualsKdt) {
  // Small-error linearisation: each step removes the fraction alpha = k dt of the error (Eq. 13-14).
  GaussNewtonFilter f(Params(GaussNewtonParams::Form::kReduced, 2.0));
  const Vec3 n_N = Normalized(testing::EarthField());
  f.SetReferenceField(n_N);
  const Quat truth = Quat::Identity();
  f.SetOrientation(FromAxisAngle({1, 0, 0}, 0.01));
  const Vec3 acc{0, 0, -testing::kG}, mag = n_N;
  f.Update({0, 0, 0}, acc, mag, 0.01);
  EXPECT_NEAR(AngleBetween(f.OrientationNed(), truth), 0.01 * (1 - 2.0 * 0.01), 1e-6);
}

TEST(GaussNewtonFilter, SixDKeepsInclination) {
  const Quat q = FromEulerZYX({0.4, 0.6, -0.3});
  GaussNewtonFilter f(Params(GaussNewtonParams::Form::kReduced, 2.0));
  f.SetOrientation(FromAxisAngle({1, 0, 0}, 0.2) * q);
  const auto s = testing::Generate(testing::Static(q), 0, 10, 100);
  for (const auto& x : s) f.Update(x.gyr, x.acc, {NAN, NAN, NAN}, 0.01);
  const Vec3 down_est = RotateInverse(f.OrientationNed(), {0, 0, 1});
  const Vec3 down_true = RotateInverse(q, {0, 0, 1});
  EXPECT_LT(std::acos(std::min(1.0, Dot(down_est, down_true))) / kDeg, 0.01);
}

TEST(GaussNewtonFilter, RejectsInvalidParametersByName) {
  GaussNewtonParams p;
  p.rho = 0;
  try {
    GaussNewtonFilter f(p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rho"), std::string::npos);
  }
}

TEST(InitialOrientation, TriadRecoversTheAttitudeFromOneSample) {
  for (const Quat& q : testing::CubeRotations()) {
    const auto s = testing::Read(testing::Static(q), 0, testing::EarthField());
    EXPECT_LT(AngleDeg(InitialOrientation(s.acc, s.mag), q), 1e-9);
  }
}

}  // namespace
}  // namespace mocap::fusion
