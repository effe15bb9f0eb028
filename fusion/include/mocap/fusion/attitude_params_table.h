#pragma once
// Name -> field table of AttitudeParams, for flags and config files (pure).
#include <string>
#include <vector>

#include "mocap/fusion/attitude_estimator.h"

namespace mocap::fusion {

struct ParamInfo {
  std::string name;   // e.g. "tau_acc"
  std::string unit;   // e.g. "s"
  std::string help;   // one line
};

/// Every tunable field of AttitudeParams except `frame`.
const std::vector<ParamInfo>& AttitudeParamInfo();
/// Sets one field by name from text ("true"/"false"/"1"/"0" for booleans). Throws
/// std::invalid_argument naming the parameter on an unknown name or a malformed value.
void SetAttitudeParam(AttitudeParams* p, const std::string& name, const std::string& value);
/// Current value as text.
std::string GetAttitudeParam(const AttitudeParams& p, const std::string& name);
/// "name = value  # unit: help" lines, one per parameter.
std::string DescribeAttitudeParams(const AttitudeParams& p);

}  // namespace mocap::fusion
