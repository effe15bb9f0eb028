#pragma once
// Orientation error metric of the BROAD benchmark (Laidig et al., Data 6(7):72, 2021). Pure.
#include <vector>

#include "mocap/common/quat.h"

namespace mocap::fusion {

/// Errors of one estimate against a reference, both body-to-earth in the same earth frame whose
/// third axis is vertical (ENU up or NED down). Radians.
struct OrientationError {
  double total = 0;        // 2 acos(|w|) of q_err = q_est q_ref^-1
  double heading = 0;      // 2 atan(|z / w|): rotation about the vertical earth axis
  double inclination = 0;  // 2 acos(sqrt(w^2 + z^2)): the remaining tilt
};
OrientationError ComputeOrientationError(const Quat& q_est, const Quat& q_ref);

/// RMSE over the samples with use[i] true and a finite error (NaN-aware), radians.
struct ErrorRmse {
  double total = 0, heading = 0, inclination = 0;
  long samples = 0;
};
ErrorRmse Rmse(const std::vector<OrientationError>& errors, const std::vector<bool>& use);

}  // namespace mocap::fusion
