#pragma once
// Flags shared by mocap-filter and mocap-filter-eval: which filter, its parameters, the frame.
#include <memory>
#include <string>

#include "mocap/common/flags.h"
#include "mocap/fusion/orientation_filter.h"

namespace mocap::fusion {

struct FilterOptions {
  std::string filter = "mocap";
  std::string frame = "NED";
  bool six_d = false;
  AttitudeParams attitude;
  GaussNewtonParams gauss_newton;
  std::string form = "reduced";
};

/// io_flags: also --frame and --6d (tools that choose the frame and the magnetometer themselves
/// leave them out).
void AddFilterFlags(FlagParser* parser, FilterOptions* o, bool io_flags = true);
/// Validates (throws FlagError / std::invalid_argument with the flag or parameter name).
FilterKind ResolveKind(const FilterOptions& o);
EarthFrame ResolveFrame(const FilterOptions& o);
std::unique_ptr<OrientationFilter> MakeFilter(const FilterOptions& o);
/// Help text listing every --param with its default.
std::string FilterFlagsEpilog();

}  // namespace mocap::fusion
