#pragma once
// Biovision BVH motion clips (pure: parses text, computes forward kinematics).
//
// BVH conventions as in the CMU/cgspeed release: channels listed per joint, local rotation
// R = product of the rotation channels in listed order (Zrotation Yrotation Xrotation -> Rz Ry Rx),
// global_child = global_parent * T(offset) * R_child; the root adds T(position). Angles in degrees.
// The world here is NED (x north, y east, z down): the clip's Y-up frame is mapped so that the
// skeleton's facing direction in the clip (+Z) is north and its up (+Y) is up; lengths are scaled
// by `unit_m` (CMU: 1 unit = 0.0564444 m).
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/common/quat.h"
#include "mocap/common/segments.h"

namespace mocap::sensor {

struct BvhJoint {
  std::string name;
  int parent = -1;          // index, -1 for the root
  Vec3 offset;              // clip units, clip frame
  std::vector<int> channels;  // 0..2 = X/Y/Z position, 3..5 = X/Y/Z rotation
  int first_channel = 0;    // index of its first value in a frame line
  bool end_site = false;
};

struct BvhClip {
  std::vector<BvhJoint> joints;   // depth-first order, end sites included
  std::vector<std::vector<double>> frames;
  double frame_time = 1.0 / 120;  // s
  int num_channels = 0;

  /// Index of a joint by name, or -1.
  int Find(std::string_view name) const;
  double duration() const { return frames.empty() ? 0.0 : (frames.size() - 1) * frame_time; }
};

/// Parses BVH text; throws std::runtime_error with the line number on malformed input.
BvhClip ParseBvh(std::string_view text);

/// Pose of every joint at one frame, in the NED world (m).
struct JointPose {
  Quat q_WJ;   // orientation of the joint frame, mapped to NED (identity = the clip's rest axes)
  Vec3 p_W;    // position of the joint origin, m
};
std::vector<JointPose> ForwardKinematics(const BvhClip& clip, int frame, double unit_m = 0.0564444);

/// The rotation taking clip-frame vectors (Y up, facing +Z, left +X) to NED.
Quat ClipToNed();

/// The CMU skeleton's joint for a segment ("l_forearm" -> "LeftForeArm"), and the joint at the
/// segment's outboard end ("LeftHand"; end sites are "<joint>_end").
std::string CmuJointForSegment(Segment s);
std::string CmuOutboardJoint(Segment s);

}  // namespace mocap::sensor
