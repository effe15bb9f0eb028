#pragma once
// The attitude filters' stress suite (pure, deterministic): randomised simulated recordings of one
// MARG sensor in conditions that a tuning set of 14 lab trials does not cover - magnets attached
// and nearby at 1-10 cm or carried past, steel around the workspace, a field whose direction
// turns across the space the sensor is carried through, taps, vibration, fast translation, long
// rest, rotation near the gyro's range and many boards' error draws. Each trial is a board drawn
// from its seed (sensor::ErrorModel::LowCostMems with a gyro g-sensitivity of ~0.1 deg/s/g per axis,
// the datasheets' typical value: a bias found at rest is wrong once the board turns), calibrated
// by mocap-calibrate's own procedure
// in the simulator, then moved (sensor::RandomMotion) in its condition; the recording is what a
// calibrated sensor delivers (SI units) with the truth beside it.
#include <cstdint>
#include <string>
#include <vector>

#include "mocap/common/quat.h"
#include "mocap/sensor/calibration.h"
#include "mocap/sensor/error_model.h"
#include "mocap/sensor/simulator.h"

namespace mocap::simulation {

/// The condition classes, in the suite's order.
const std::vector<std::string>& StressConditions();
/// One line on what a condition is (for tables and --help). Throws std::invalid_argument if unknown.
std::string StressConditionText(const std::string& condition);

struct StressRecording {
  std::string name;        // "<condition>_<index>", e.g. "gradient_2"
  std::string condition;
  double rate_hz = 200;
  std::vector<double> t;                // s
  std::vector<Vec3> gyr, acc, mag;      // calibrated: rad/s, m/s^2, uT (sensor frame)
  std::vector<Quat> truth;              // q_NS, sensor to NED
  std::vector<bool> movement;           // scored samples: from the first motion on
  int gyro_saturated = 0, accel_saturated = 0, mag_saturated = 0;  // samples clipped
  std::string description;              // the drawn parameters
};

/// Trial `index` (0, 1, ...) of a condition; `duration_scale` shortens (or lengthens) the motion
/// part (tests use short trials). Deterministic: the same arguments give the same recording.
/// Throws std::invalid_argument for an unknown condition.
StressRecording MakeStressRecording(const std::string& condition, int index, double duration_scale = 1.0);

/// The calibration mocap-calibrate's guided procedure finds for a simulated board (its session
/// simulated at 100 Hz with `seed`). Throws std::runtime_error if the procedure fails.
sensor::Calibration CalibrateSimulatedBoard(const sensor::ErrorModel& errors, uint64_t seed,
                                            const sensor::SiteField& site = {});

}  // namespace mocap::simulation
