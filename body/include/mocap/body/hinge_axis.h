#pragma once
// Functional calibration of a hinge joint (pure): the joint's axis identified from the angular
// rates of the sensors on its two segments while the joint moves (walking, a few flexions), and a
// segment's alignment turned so that its lateral (y) axis is that hinge axis: the segment frames
// become anatomical about the knee (or elbow) whatever the standing posture was.
//
// Method: Seel, Raisch, Schauer, "IMU-based joint angle measurement for gait analysis", Sensors
// 14(4):6891-6909, 2014, section 2.2: for a hinge, the parts of the two segments' rates
// perpendicular to the axis have equal lengths, |g1 x j1| = |g2 x j2|, at every sample; j1 (in
// sensor 1's frame) and j2 (in sensor 2's) minimise the sum of the squared differences, solved by
// Gauss-Newton on their spherical coordinates. Each axis is found up to its sign.
#include <optional>
#include <vector>

#include "mocap/body/body_model.h"

namespace mocap::body {

struct HingeAxes {
  Vec3 j1, j2;          // unit axis in each sensor's frame
  double rms = 0;       // rad/s: RMS of |g1 x j1| - |g2 x j2| at the solution
  double excitation = 0;  // rad/s: RMS of the rates about the axis (how much the joint moved)
  int iterations = 0;
};

/// From pairs of bias-corrected rates (rad/s, each in its own sensor's frame) at common instants.
/// `j1_guess`, `j2_guess`: where to start (e.g. each segment's lateral axis in its sensor's frame from
/// a reference capture). std::nullopt with fewer than 50 pairs, or when the joint barely moved
/// (excitation below 0.5 rad/s) or the fit does not converge.
std::optional<HingeAxes> EstimateHingeAxes(const std::vector<Vec3>& g1, const std::vector<Vec3>& g2, Vec3 j1_guess,
                                           Vec3 j2_guess);

}  // namespace mocap::body
