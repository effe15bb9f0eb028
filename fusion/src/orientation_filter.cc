#include "mocap/fusion/orientation_filter.h"

namespace mocap::fusion {
namespace {

// Any filter with Update(gyr, acc, mag, dt) and Orientation() behind the common interface.
template <class Filter, class Params>
class Adapter final : public OrientationFilter {
 public:
  explicit Adapter(const Params& p) : f_(p) {}
  void Update(Vec3 g, Vec3 a, Vec3 m, double dt) override { f_.Update(g, a, m, dt); }
  Quat Orientation() const override { return f_.Orientation(); }

 private:
  Filter f_;
};

}  // namespace

std::optional<FilterKind> FilterKindFromName(std::string_view n) {
  if (n == "mocap") return FilterKind::kEstimator;
  if (n == "paper") return FilterKind::kGaussNewton;
  return std::nullopt;
}

std::string_view FilterKindName(FilterKind k) { return k == FilterKind::kEstimator ? "mocap" : "paper"; }

std::unique_ptr<OrientationFilter> MakeFilter(FilterKind kind, const AttitudeParams& attitude,
                                              const GaussNewtonParams& gauss_newton, EarthFrame frame) {
  if (kind == FilterKind::kGaussNewton) {
    GaussNewtonParams p = gauss_newton;
    p.frame = frame;
    return std::make_unique<Adapter<GaussNewtonFilter, GaussNewtonParams>>(p);
  }
  AttitudeParams p = attitude;
  p.frame = frame;
  return std::make_unique<Adapter<AttitudeEstimator, AttitudeParams>>(p);
}

}  // namespace mocap::fusion
