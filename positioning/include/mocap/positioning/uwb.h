#pragma once
// RF/UWB ranging tags of the Decawave DWM1001 kind (pure). The tag's shell prints, per location
// update, one of:
//   lec: "DIST,<n>,AN0,<id>,<x>,<y>,<z>,<range>,AN1,...,POS,<x>,<y>,<z>,<qf>"   (CSV, ranges + position)
//   lep: "POS,<x>,<y>,<z>,<qf>"                                                   (CSV, position only)
// with positions in metres in the anchor frame A (x, y horizontal, z up, right-handed) and a quality
// factor 0..100. A "DIST" line without a POS part (not enough anchors) is ranges only: no position.
// AnchorTransform maps A to the site frame W (NED): a heading of A's x axis and A's origin in W.
#include <string_view>

#include "mocap/common/quat.h"

namespace mocap::positioning {

enum class UwbResult {
  kPosition,    // a position (in *out)
  kRangesOnly,  // a valid DIST line without a position
  kIgnored,     // a shell prompt, echo or empty line
  kMalformed,   // looks like lec/lep but a field is missing or not a number
};
const char* UwbResultName(UwbResult r);

struct UwbPosition {
  Vec3 p_A;            // m, anchor frame
  int quality = 0;     // 0..100
  int anchors = -1;    // anchors ranged (lec), -1 if unknown (lep)
};

UwbResult ParseUwbLine(std::string_view line, UwbPosition* out);

struct AnchorTransform {
  double heading_deg = 0;  // heading of A's x axis, degrees clockwise from north (A's y is 90 deg left of x)
  Vec3 origin_W;           // A's origin in W (NED), m
  /// A -> W (NED).
  Vec3 ToSite(Vec3 p_A) const;
  /// W -> A.
  Vec3 FromSite(Vec3 p_W) const;
};

}  // namespace mocap::positioning
