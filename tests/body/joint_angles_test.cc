// Joint angles: each joint's clinical signs by single rotations, the decomposition's exactness, and
// its independence of the world frame.
#include "mocap/body/joint_angles.h"

#include <gtest/gtest.h>

#include <random>

namespace mocap::body {
namespace {

constexpr double kDeg = M_PI / 180;
Quat Ry(double d) { return FromAxisAngle({0, 1, 0}, d * kDeg); }
Quat Rx(double d) { return FromAxisAngle({1, 0, 0}, d * kDeg); }
Quat Rz(double d) { return FromAxisAngle({0, 0, 1}, d * kDeg); }

JointAngles Of(Joint j, const Quat& child_in_parent) { return ComputeJointAngles(j, Quat::Identity(), child_in_parent); }

TEST(JointAngles, TheClinicalSignsOfEachJoint) {
  const Quat I = Quat::Identity();
  // Hips: the thigh swings forward (its distal end toward +x) = flexion, for both sides.
  EXPECT_GT(Rotate(Ry(30), {0, 0, 1}).x, 0);
  EXPECT_NEAR(Of(Joint::kLeftHip, Ry(30)).flexion, 30, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightHip, Ry(30)).flexion, 30, 1e-9);
  // Abduction: the left thigh out to the left (-y), the right one to the right (+y).
  EXPECT_LT(Rotate(Rx(20), {0, 0, 1}).y, 0);
  EXPECT_NEAR(Of(Joint::kLeftHip, Rx(20)).abduction, 20, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightHip, Rx(-20)).abduction, 20, 1e-9);
  // Internal rotation: the front of the left thigh toward the right (+y), of the right toward -y.
  EXPECT_NEAR(Of(Joint::kLeftHip, Rz(15)).rotation, 15, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightHip, Rz(-15)).rotation, 15, 1e-9);
  // Knees: the shank swings back (the ankle behind the knee) = flexion; forward = hyperextension.
  EXPECT_LT(Rotate(Ry(-40), {0, 0, 1}).x, 0);
  EXPECT_NEAR(Of(Joint::kLeftKnee, Ry(-40)).flexion, 40, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightKnee, Ry(-40)).flexion, 40, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightKnee, Ry(5)).flexion, -5, 1e-9);
  // Ankles: toes up (the foot's forward axis toward -z) = dorsiflexion; the sole toward the midline
  // = inversion.
  EXPECT_LT(Rotate(Ry(10), {1, 0, 0}).z, 0);
  EXPECT_NEAR(Of(Joint::kLeftAnkle, Ry(10)).flexion, 10, 1e-9);
  EXPECT_GT(Rotate(Rx(-12), {0, 0, 1}).y, 0);  // the left sole toward +y (the midline)
  EXPECT_NEAR(Of(Joint::kLeftAnkle, Rx(-12)).abduction, 12, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightAnkle, Rx(12)).abduction, 12, 1e-9);
  // Elbows and shoulders: the forearm / arm forward = flexion; the arm out sideways = abduction.
  EXPECT_NEAR(Of(Joint::kLeftElbow, Ry(90)).flexion, 90, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightShoulder, Ry(45)).flexion, 45, 1e-9);
  EXPECT_NEAR(Of(Joint::kLeftShoulder, Rx(60)).abduction, 60, 1e-9);
  EXPECT_NEAR(Of(Joint::kRightShoulder, Rx(-60)).abduction, 60, 1e-9);
  // Spine: the chest rises along -z; leaning forward moves its top toward +x.
  EXPECT_GT(Rotate(Ry(-20), {0, 0, -1}).x, 0);
  EXPECT_NEAR(Of(Joint::kLumbar, Ry(-20)).flexion, 20, 1e-9);
  EXPECT_GT(Rotate(Rx(10), {0, 0, -1}).y, 0);  // top to the right
  EXPECT_NEAR(Of(Joint::kLumbar, Rx(10)).abduction, 10, 1e-9);
  EXPECT_NEAR(Of(Joint::kNeck, Rz(25)).rotation, 25, 1e-9);
  // The reference pose is zero everywhere.
  for (int j = 0; j < kNumJoints; ++j) {
    const JointAngles a = ComputeJointAngles(static_cast<Joint>(j), I, I);
    EXPECT_EQ(a.flexion, 0);
    EXPECT_EQ(a.abduction, 0);
    EXPECT_EQ(a.rotation, 0);
  }
}

TEST(JointAngles, DecomposesExactlyAndIndependentlyOfTheWorldFrame) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-80, 80), w(-180, 180);
  for (int i = 0; i < 200; ++i) {
    const double a = u(rng), b = u(rng), c = u(rng);
    const Quat world = Normalized(Quat{w(rng), w(rng), w(rng), w(rng)});
    const Quat parent = world * Rz(w(rng)) * Rx(u(rng));
    const Quat child = parent * Ry(a) * Rx(b) * Rz(c);
    const JointAngles j = ComputeJointAngles(Joint::kLeftHip, parent, child);
    EXPECT_NEAR(j.flexion, a, 1e-7);
    EXPECT_NEAR(j.abduction, b, 1e-7);
    EXPECT_NEAR(j.rotation, c, 1e-7);
  }
}

TEST(JointAngles, NamesAndSegments) {
  EXPECT_EQ(JointName(Joint::kLeftKnee), "l_knee");
  EXPECT_EQ(JointParent(Joint::kRightAnkle), Segment::kRightShank);
  EXPECT_EQ(JointChild(Joint::kRightAnkle), Segment::kRightFoot);
  EXPECT_EQ(JointParent(Joint::kNeck), Segment::kChest);
  EXPECT_EQ(JointChild(Joint::kLumbar), Segment::kChest);
}

}  // namespace
}  // namespace mocap::body
