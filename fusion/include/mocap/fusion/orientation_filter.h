#pragma once
// One interface over the attitude filters, for the tools and the fusion process.
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "mocap/fusion/attitude_estimator.h"
#include "mocap/fusion/gauss_newton_filter.h"

namespace mocap::fusion {

enum class FilterKind {
  kEstimator,    // "mocap": AttitudeEstimator, the product filter (default)
  kGaussNewton,  // "paper": the seed paper's Gauss-Newton complementary filter
};
std::optional<FilterKind> FilterKindFromName(std::string_view name);  // "mocap" | "paper"
std::string_view FilterKindName(FilterKind k);

class OrientationFilter {
 public:
  virtual ~OrientationFilter() = default;
  /// gyr rad/s, acc m/s^2, mag any unit or NaN (6D), dt s.
  virtual void Update(Vec3 gyr, Vec3 acc, Vec3 mag, double dt) = 0;
  /// Body-to-earth in the configured frame.
  virtual Quat Orientation() const = 0;
};

/// The filter of `kind`, in `frame` (overrides the frame in the parameter structs).
std::unique_ptr<OrientationFilter> MakeFilter(FilterKind kind, const AttitudeParams& attitude,
                                              const GaussNewtonParams& gauss_newton, EarthFrame frame);

}  // namespace mocap::fusion
