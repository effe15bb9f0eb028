#pragma once
// Physical constants shared by every layer (pure).

namespace mocap {

inline constexpr double kGravity = 9.80665;  // standard gravity, m/s^2 (along +z, down, in NED)

}  // namespace mocap
