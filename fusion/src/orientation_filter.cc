#include "mocap/fusion/orientation_filter.h"

namespace mocap::fusion {
namespace {

class EstimatorAdapter final : public OrientationFilter {
 public:
  explicit EstimatorAdapter(const AttitudeParams& p) : f_(p) {}
  void Update(Vec3 g, Vec3 a, Vec3 m, double dt) override { f_.Update(g, a, m, dt); }
  Quat Orientation() const override { return f_.Orientation(); }

 private:
  AttitudeEstimator f_;
};

class GaussNewtonAdapter final : public OrientationFilter {
 public:
  explicit GaussNewtonAdapter(const GaussNewtonParams& p) : f_(p) {}
  void Update(Vec3 g, Vec3 a, Vec3 m, double dt) override { f_.Update(g, a, m, dt); }
  Quat Orientation() const override { return f_.Orientation(); }

 private:
  GaussNewtonFilter f_;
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
    return std::make_unique<GaussNewtonAdapter>(p);
  }
  AttitudeParams p = attitude;
  p.frame = frame;
  return std::make_unique<EstimatorAdapter>(p);
}

}  // namespace mocap::fusion
