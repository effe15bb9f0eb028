#include "mocap/body/joint_angles.h"

#include <algorithm>
#include <cmath>

namespace mocap::body {
namespace {

struct JointInfo {
  std::string_view name;
  Segment parent, child;
  // Signs applied to a, b, c of R = Ry(a) Rx(b) Rz(c) for the clinical angles.
  double sa, sb, sc;
};

// Ry(a): +a moves z (down) toward x (forward): a limb hanging from the joint swings forward; a
// segment rising from it (the chest, the head: along -z) leans back. Rx(b): +b moves z toward -y
// (left), so a segment rising from the joint leans right. Rz(c): +c turns x (forward) toward y (right).
constexpr JointInfo kJoints[kNumJoints] = {
    {"lumbar", Segment::kPelvis, Segment::kChest, -1, +1, +1},
    {"neck", Segment::kChest, Segment::kHead, -1, +1, +1},
    {"l_shoulder", Segment::kChest, Segment::kLeftUpperArm, +1, +1, +1},
    {"l_elbow", Segment::kLeftUpperArm, Segment::kLeftForearm, +1, +1, +1},
    {"l_wrist", Segment::kLeftForearm, Segment::kLeftHand, +1, +1, +1},
    {"r_shoulder", Segment::kChest, Segment::kRightUpperArm, +1, -1, -1},
    {"r_elbow", Segment::kRightUpperArm, Segment::kRightForearm, +1, -1, -1},
    {"r_wrist", Segment::kRightForearm, Segment::kRightHand, +1, -1, -1},
    {"l_hip", Segment::kPelvis, Segment::kLeftThigh, +1, +1, +1},
    {"l_knee", Segment::kLeftThigh, Segment::kLeftShank, -1, +1, +1},
    {"l_ankle", Segment::kLeftShank, Segment::kLeftFoot, +1, -1, +1},
    {"r_hip", Segment::kPelvis, Segment::kRightThigh, +1, -1, -1},
    {"r_knee", Segment::kRightThigh, Segment::kRightShank, -1, -1, -1},
    {"r_ankle", Segment::kRightShank, Segment::kRightFoot, +1, +1, -1},
};

const JointInfo& Info(Joint j) { return kJoints[std::clamp(static_cast<int>(j), 0, kNumJoints - 1)]; }

}  // namespace

std::string_view JointName(Joint j) { return Info(j).name; }
Segment JointParent(Joint j) { return Info(j).parent; }
Segment JointChild(Joint j) { return Info(j).child; }

JointAngles ComputeJointAngles(Joint j, const Quat& q_W_parent, const Quat& q_W_child) {
  const Mat3 R = ToRotationMatrix(Normalized(Conj(q_W_parent) * q_W_child));
  // R = Ry(a) Rx(b) Rz(c): R[1][2] = -sin b, R[0][2] = sin a cos b, R[2][2] = cos a cos b,
  // R[1][0] = cos b sin c, R[1][1] = cos b cos c.
  const double b = std::asin(std::clamp(-R.m[1][2], -1.0, 1.0));
  const double a = std::atan2(R.m[0][2], R.m[2][2]);
  const double c = std::atan2(R.m[1][0], R.m[1][1]);
  const JointInfo& in = Info(j);
  const double k = 180 / M_PI;
  return {in.sa * a * k, in.sb * b * k, in.sc * c * k};
}

}  // namespace mocap::body
