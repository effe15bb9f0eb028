#include "mocap/fusion/earth_frame.h"

#include <cctype>
#include <string>

namespace mocap::fusion {

std::string_view EarthFrameName(EarthFrame f) { return f == EarthFrame::kNed ? "NED" : "ENU"; }

std::optional<EarthFrame> EarthFrameFromName(std::string_view s) {
  std::string u;
  for (char c : s) u += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (u == "NED") return EarthFrame::kNed;
  if (u == "ENU") return EarthFrame::kEnu;
  return std::nullopt;
}

Quat FrameFromNed(EarthFrame f) {
  if (f == EarthFrame::kNed) return Quat::Identity();
  const double h = std::sqrt(0.5);
  return {0.0, h, h, 0.0};
}

Vec3 NedToFrame(Vec3 v, EarthFrame f) { return f == EarthFrame::kNed ? v : Vec3{v.y, v.x, -v.z}; }
Vec3 FrameToNed(Vec3 v, EarthFrame f) { return f == EarthFrame::kNed ? v : Vec3{v.y, v.x, -v.z}; }

}  // namespace mocap::fusion
