#pragma once
// The site's local frame (pure; wraps GeographicLib's LocalCartesian, which is ENU). mocap's site
// frame W is NED (x north, y east, z down), metres from the site origin; ENU exists only through
// ToEnu/FromEnu here. Double precision end to end: sub-millimetre over tens of kilometres.
#include <memory>

#include "mocap/common/quat.h"

namespace GeographicLib {
class LocalCartesian;
}

namespace mocap::positioning {

struct Geodetic {
  double latitude_deg = 0, longitude_deg = 0, height_m = 0;  // WGS84, height above the ellipsoid
};

class SiteFrame {
 public:
  /// Throws std::invalid_argument naming site.latitude / site.longitude when out of range.
  explicit SiteFrame(const Geodetic& origin);
  ~SiteFrame();
  SiteFrame(const SiteFrame&) = delete;
  SiteFrame& operator=(const SiteFrame&) = delete;

  /// Geodetic -> W (NED, m).
  Vec3 Forward(const Geodetic& g) const;
  /// W (NED, m) -> geodetic.
  Geodetic Reverse(Vec3 p_W) const;
  const Geodetic& origin() const { return origin_; }

  static Vec3 ToEnu(Vec3 ned) { return {ned.y, ned.x, -ned.z}; }
  static Vec3 FromEnu(Vec3 enu) { return {enu.y, enu.x, -enu.z}; }

 private:
  Geodetic origin_;
  std::unique_ptr<GeographicLib::LocalCartesian> lc_;
};

/// Geodesic distance on the WGS84 ellipsoid (GeographicLib::Geodesic), m.
double GeodesicDistance(const Geodetic& a, const Geodetic& b);

}  // namespace mocap::positioning
