#include "filter_cli.h"

#include "mocap/fusion/attitude_params_table.h"

namespace mocap::fusion {

void AddFilterFlags(FlagParser* p, FilterOptions* o, bool io_flags) {
  p->AddString("filter", 0, &o->filter, "NAME",
               "mocap (the product estimator) or paper (the seed paper's Gauss-Newton filter)");
  if (io_flags) {
    p->AddString("frame", 0, &o->frame, "NED|ENU", "earth frame of the output quaternion");
    p->AddBool("6d", 0, &o->six_d, "ignore the magnetometer (gyro + accelerometer only)");
  }
  p->AddKeyValue("param", 'p', "NAME=VALUE", "set a mocap filter parameter (repeatable; list below)",
                 [o](const std::string& name, const std::string& value) {
                   try {
                     SetAttitudeParam(&o->attitude, name, value);
                   } catch (const std::invalid_argument& e) {
                     throw FlagError(std::string("--param: ") + e.what());
                   }
                 });
  p->AddDouble("gain", 0, &o->gauss_newton.gain, "paper filter: gain k of Eq. 14, 1/s");
  p->AddDouble("rho", 0, &o->gauss_newton.rho, "paper filter: magnetometer weight rho of Eq. 20");
  p->AddString("form", 0, &o->form, "full|reduced", "paper filter: Gauss-Newton form (Eq. 11 or 16-19)");
  p->AddInt("iterations", 0, &o->gauss_newton.iterations, "paper filter: Gauss-Newton iterations per sample");
}

FilterKind ResolveKind(const FilterOptions& o) {
  const auto k = FilterKindFromName(o.filter);
  if (!k) throw FlagError("--filter: '" + o.filter + "' is neither 'mocap' nor 'paper'");
  return *k;
}

EarthFrame ResolveFrame(const FilterOptions& o) {
  const auto f = EarthFrameFromName(o.frame);
  if (!f) throw FlagError("--frame: '" + o.frame + "' is neither NED nor ENU");
  return *f;
}

std::unique_ptr<OrientationFilter> MakeFilter(const FilterOptions& o) {
  GaussNewtonParams gn = o.gauss_newton;
  if (o.form == "full") gn.form = GaussNewtonParams::Form::kFull;
  else if (o.form == "reduced") gn.form = GaussNewtonParams::Form::kReduced;
  else throw FlagError("--form: '" + o.form + "' is neither full nor reduced");
  return fusion::MakeFilter(ResolveKind(o), o.attitude, gn, ResolveFrame(o));
}

std::string FilterFlagsEpilog() {
  return "Parameters of the mocap filter (--param NAME=VALUE), with defaults:\n" +
         DescribeAttitudeParams(AttitudeParams{});
}

}  // namespace mocap::fusion
