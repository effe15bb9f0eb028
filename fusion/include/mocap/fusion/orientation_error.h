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

/// The constant rotation about the vertical earth axis that best aligns the estimates to the
/// reference over the used samples (the circular mean of the heading part 2 atan2(z, w) of
/// q_est q_ref^-1), rad. For a 6D filter, whose heading is arbitrary, and for comparing a 9D
/// heading's changes with a 6D one's drift: apply it as FromRotationVector({0, 0, -offset}) * q_est.
double MeanHeadingOffset(const std::vector<Quat>& est, const std::vector<Quat>& ref, const std::vector<bool>& use);
/// The errors of est against ref with that offset removed.
std::vector<OrientationError> HeadingAlignedErrors(const std::vector<Quat>& est, const std::vector<Quat>& ref,
                                                   const std::vector<bool>& use);

}  // namespace mocap::fusion
