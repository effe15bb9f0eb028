#pragma once
// Postures to BVH and CSV (pure: builds text).
//
// BVH: the 15-segment skeleton as a standard Biovision hierarchy (ROOT pelvis with 6 channels,
// every other segment 3, "Zrotation Yrotation Xrotation", R = Rz Ry Rx, degrees), in the CMU
// convention that Blender and the CMU clips use: Y up, facing +Z (north), left +X; centimetres.
// The rest pose (all zero) is the model's reference pose; offsets come from the postures' own joint
// positions (the model is rigid), so the exported skeleton is the one fusion used.
#include <array>
#include <string>
#include <vector>

#include "mocap/common/quat.h"
#include "mocap/common/segments.h"

namespace mocap::fusion {

struct PostureFrame {
  int64_t utime = 0;
  std::array<Quat, kNumSegments> q_WS;        // NED
  std::array<Vec3, kNumSegments> inboard, outboard;  // m, NED
  std::array<int8_t, kNumSegments> state{};
};

/// BVH text of a sequence of postures at frame_time s. Throws std::invalid_argument when empty.
std::string WriteBvh(const std::vector<PostureFrame>& frames, double frame_time);

/// The BVH frame time of a sequence: the median interval between its postures, s (0.01 when it
/// has fewer than two or they share one time).
double MedianFrameTime(const std::vector<PostureFrame>& frames);

/// CSV: header "utime,wearer,segment,state,qw,qx,qy,qz,in_x,in_y,in_z,out_x,out_y,out_z"
/// (us, -, segment name, body_posture_t.SEGMENT_*, NED quaternion, m NED), one row per segment.
std::string PostureCsvHeader();
std::string PostureCsvRows(const std::string& wearer, const PostureFrame& f);

/// The rotation from NED to the BVH frame above.
Quat NedToBvh();

}  // namespace mocap::fusion
