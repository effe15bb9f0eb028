#pragma once
// Joint angles from segment orientations (pure), in the body model's frames: every segment frame
// is x forward, y to the wearer's right, z down in the reference pose (body_model.h), so a joint's
// angles are zero in the pose the reference capture took.
//
// The child's orientation relative to its parent, R = R_parent^T R_child, is decomposed as
// R = Ry(a) Rx(b) Rz(c): first about the parent's lateral axis (flexion/extension), then about the
// floating forward axis (ab/adduction), then about the child's long axis (axial rotation); the
// order of the joint coordinate system of Grood and Suntay (1983, J Biomech Eng 105:136) and of the
// ISB recommendations (Wu et al. 2002, J Biomech 35:543) for the lower limb, with the axes of this
// model. Signs are the clinical ones, mirrored between the sides:
//   hip, shoulder   flexion +: the limb swings forward; abduction +: away from the midline;
//                   internal rotation +: the front turns toward the midline
//   knee            flexion +: the shank swings back (hyperextension < 0); abduction (valgus) + and
//                   internal rotation + as at the hip
//   elbow           flexion +: the forearm swings forward
//   ankle           dorsiflexion +: the toes come up; inversion +: the sole turns toward the midline
//   wrist           flexion +: the hand swings forward (the model knows no palm direction)
//   lumbar, neck    flexion +: the upper segment leans forward; lateral bend + to the right;
//                   rotation + to the right
// The middle angle is where the decomposition is singular (|b| = 90 deg); a body's joints stay far
// from it.
#include <array>
#include <string_view>

#include "mocap/common/quat.h"
#include "mocap/common/segments.h"

namespace mocap::body {

enum class Joint : int {
  kLumbar = 0, kNeck,
  kLeftShoulder, kLeftElbow, kLeftWrist,
  kRightShoulder, kRightElbow, kRightWrist,
  kLeftHip, kLeftKnee, kLeftAnkle,
  kRightHip, kRightKnee, kRightAnkle,
};
inline constexpr int kNumJoints = 14;

/// "lumbar", "neck", "l_shoulder", "l_elbow", "l_wrist", ..., "r_ankle".
std::string_view JointName(Joint j);
/// The joint's proximal and distal segments.
Segment JointParent(Joint j);
Segment JointChild(Joint j);

struct JointAngles {
  double flexion = 0;    // deg (dorsiflexion at the ankle)
  double abduction = 0;  // deg (inversion at the ankle; lateral bend to the right for the spine)
  double rotation = 0;   // deg (internal rotation; to the right for the spine)
};

/// The angles of joint j from its segments' orientations in one frame (any common world frame).
JointAngles ComputeJointAngles(Joint j, const Quat& q_W_parent, const Quat& q_W_child);

}  // namespace mocap::body
