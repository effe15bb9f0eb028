#include "mocap/positioning/site_frame.h"

#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/LocalCartesian.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

namespace mocap::positioning {

SiteFrame::SiteFrame(const Geodetic& o) : origin_(o) {
  if (!(std::fabs(o.latitude_deg) <= 90)) throw std::invalid_argument("site.latitude must be in [-90, 90] deg");
  if (!(std::fabs(o.longitude_deg) <= 540)) throw std::invalid_argument("site.longitude must be in [-540, 540] deg");
  if (!std::isfinite(o.height_m)) throw std::invalid_argument("site.height must be finite");
  lc_ = std::make_unique<GeographicLib::LocalCartesian>(o.latitude_deg, o.longitude_deg, o.height_m);
}

SiteFrame::~SiteFrame() = default;

Vec3 SiteFrame::Forward(const Geodetic& g) const {
  double e = 0, n = 0, u = 0;
  lc_->Forward(g.latitude_deg, g.longitude_deg, g.height_m, e, n, u);
  return FromEnu({e, n, u});
}

Geodetic SiteFrame::Reverse(Vec3 p) const {
  const Vec3 enu = ToEnu(p);
  Geodetic g;
  lc_->Reverse(enu.x, enu.y, enu.z, g.latitude_deg, g.longitude_deg, g.height_m);
  return g;
}

double GeodesicDistance(const Geodetic& a, const Geodetic& b) {
  double s = 0;
  GeographicLib::Geodesic::WGS84().Inverse(a.latitude_deg, a.longitude_deg, b.latitude_deg, b.longitude_deg, s);
  return s;
}

}  // namespace mocap::positioning
