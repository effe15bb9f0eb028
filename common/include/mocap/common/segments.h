#pragma once
// The 15 body segments, their indices (same as body_posture_t.SEG_*) and names.
#include <array>
#include <optional>
#include <string_view>

namespace mocap {

enum class Segment : int {
  kPelvis = 0, kChest, kHead,
  kLeftUpperArm, kLeftForearm, kLeftHand,
  kRightUpperArm, kRightForearm, kRightHand,
  kLeftThigh, kLeftShank, kLeftFoot,
  kRightThigh, kRightShank, kRightFoot,
};
inline constexpr int kNumSegments = 15;

/// Channel/config names: "pelvis", "chest", "head", "l_upper_arm", "l_forearm", "l_hand",
/// "r_upper_arm", "r_forearm", "r_hand", "l_thigh", "l_shank", "l_foot", "r_thigh", "r_shank", "r_foot".
std::string_view SegmentName(Segment s);
std::optional<Segment> SegmentFromName(std::string_view name);
std::optional<Segment> SegmentFromIndex(int index);

}  // namespace mocap
