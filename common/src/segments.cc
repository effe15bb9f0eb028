#include "mocap/common/segments.h"

namespace mocap {
namespace {
constexpr std::array<std::string_view, kNumSegments> kNames = {
    "pelvis",      "chest",     "head",   "l_upper_arm", "l_forearm",
    "l_hand",      "r_upper_arm", "r_forearm", "r_hand", "l_thigh",
    "l_shank",     "l_foot",    "r_thigh", "r_shank",    "r_foot"};
}  // namespace

std::string_view SegmentName(Segment s) { return kNames.at(static_cast<int>(s)); }

std::optional<Segment> SegmentFromName(std::string_view name) {
  for (int i = 0; i < kNumSegments; ++i)
    if (kNames[i] == name) return static_cast<Segment>(i);
  return std::nullopt;
}

std::optional<Segment> SegmentFromIndex(int index) {
  if (index < 0 || index >= kNumSegments) return std::nullopt;
  return static_cast<Segment>(index);
}

}  // namespace mocap
