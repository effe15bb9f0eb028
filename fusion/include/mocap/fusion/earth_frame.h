#pragma once
// The earth-frame convention, chosen in one place.
//
// Internally every filter and the body model work in NED (x north, y east, z down), the paper's frame.
// ENU (x east, y north, z up) exists only at the edges, converted by the functions below and nowhere else.
#include <optional>
#include <string_view>

#include "mocap/common/quat.h"

namespace mocap::fusion {

enum class EarthFrame { kNed, kEnu };

std::string_view EarthFrameName(EarthFrame f);                   // "NED" / "ENU"
std::optional<EarthFrame> EarthFrameFromName(std::string_view s);  // case-insensitive

/// q_FN: orientation of the NED frame in frame F (identity for NED). The NED->ENU change of basis is
/// the 180 deg rotation about the axis (1, 1, 0)/sqrt(2): it swaps x and y and negates z.
Quat FrameFromNed(EarthFrame f);

/// q_FB = q_FN * q_NB: a body orientation given in NED expressed in frame F.
inline Quat NedToFrame(const Quat& q_NB, EarthFrame f) {
  return f == EarthFrame::kNed ? q_NB : FrameFromNed(f) * q_NB;
}
/// q_NB = q_FN^-1 * q_FB.
inline Quat FrameToNed(const Quat& q_FB, EarthFrame f) {
  return f == EarthFrame::kNed ? q_FB : Conj(FrameFromNed(f)) * q_FB;
}
/// A vector given in NED expressed in frame F, and back.
Vec3 NedToFrame(Vec3 v_N, EarthFrame f);
Vec3 FrameToNed(Vec3 v_F, EarthFrame f);

}  // namespace mocap::fusion
