#pragma once
// The guided calibration procedure (pure state machine): it is fed raw samples in time order,
// tells the person what to do next, waits for stillness, averages with progress, checks each
// capture and asks for a redo when it is degenerate, and finally fits the calibration.
// mocap-calibrate drives it from a live raw LCM channel or a recorded raw CSV file.
#include <array>
#include <cmath>
#include <deque>
#include <string>
#include <vector>

#include "mocap/sensor/calibration.h"
#include "mocap/sensor/calibration_fit.h"
#include "mocap/sensor/raw_sample.h"

namespace mocap::sensor {

enum class CalStep {
  kGyroStill,                 // gyro null: average a static capture
  kAccelPosX, kAccelNegX, kAccelPosY, kAccelNegY, kAccelPosZ, kAccelNegZ,  // six positions
  kGyroTurnX, kGyroTurnY, kGyroTurnZ,  // gyro scale: one known turn about each axis
  kMagRotate,                 // free rotation for the magnetometer fit
  kField,                     // the local earth field reference (static)
};
const char* CalStepName(CalStep s);
/// What the person is asked to do for a step.
std::string CalStepPrompt(CalStep s, double turn_angle_deg);

struct ProcedureOptions {
  CountScale lsb;
  std::vector<CalStep> steps = {CalStep::kGyroStill, CalStep::kAccelPosX, CalStep::kAccelNegX,
                                CalStep::kAccelPosY, CalStep::kAccelNegY, CalStep::kAccelPosZ,
                                CalStep::kAccelNegZ, CalStep::kGyroTurnX, CalStep::kGyroTurnY,
                                CalStep::kGyroTurnZ, CalStep::kMagRotate, CalStep::kField};
  double still_time = 1.0;          // s of stillness before a capture starts
  double average_time = 3.0;        // s averaged per static capture
  double gyro_still_th = 0.03;      // rad/s: RMS deviation of the gyro allowed while still
  double accel_still_th = 0.15;     // m/s^2: RMS deviation of the accelerometer allowed while still
  double turn_angle_deg = 360.0;    // the known rotation of the gyro turn steps
  double turn_tolerance = 0.15;     // relative: a turn off by more is refused
  double axis_tolerance_deg = 25;   // orientation and turn axis tolerance
  double mag_time = 30.0;           // s of free rotation collected
  double min_coverage = 0.75;       // fraction of the 26 direction bins that must hold samples
  int max_redo = 5;                 // redos of one step before the procedure fails
  bool accel_full_matrix = true;    // false: the paper's per-axis six-position fit
  bool mag_ellipsoid = true;        // false: the paper's per-axis max/min
  double gravity = 9.80665;         // m/s^2
  double field_strength_uT = NAN;   // known site strength for the magnetometer scale (NaN: fit)
  std::string sensor_id;
};

struct ProcedureEvent {
  enum Kind { kPrompt, kProgress, kCaptured, kRedo, kFinished, kFailed } kind;
  CalStep step;
  std::string text;
  double progress = 0;  // 0..1 for kProgress
};

class CalibrationProcedure {
 public:
  explicit CalibrationProcedure(const ProcedureOptions& options);
  /// The first prompt.
  std::vector<ProcedureEvent> Start();
  /// One sample at time t (s, increasing). Returns what happened because of it.
  std::vector<ProcedureEvent> Feed(double t, const RawSample& s);

  bool finished() const { return state_ == State::kDone; }
  bool failed() const { return state_ == State::kFailed; }
  const Calibration& result() const { return result_; }
  /// Residuals and verdicts, one "name = value" per line (also in result().quality).
  std::string Report() const;
  CalStep current_step() const { return opt_.steps[step_]; }

 private:
  enum class State { kWaitStill, kCapture, kWaitMotion, kMoving, kSettle, kCollect, kDone, kFailed };
  struct Sample {
    double t;
    Vec3 g, a, m;
  };
  void Emit(ProcedureEvent::Kind k, std::string text, double progress = 0);
  void NextStep();
  void Redo(const std::string& why);
  void FinishCapture();
  void FinishTurn();
  void FinishMag();
  void Fit();
  bool WindowStill() const;
  Vec3 Nominal(const int32_t c[3], double lsb) const { return {lsb * c[0], lsb * c[1], lsb * c[2]}; }

  ProcedureOptions opt_;
  size_t step_ = 0;
  State state_ = State::kWaitStill;
  int redo_ = 0;
  bool hinted_ = false;  // said what the sensor shows while waiting for the asked face
  std::deque<Sample> window_;      // the last still_time seconds
  std::vector<Sample> capture_;    // current static capture / rotation
  double phase_start_ = 0;
  int last_progress_decile_ = -1;
  Vec3 turn_integral_;
  double last_t_ = NAN;
  std::vector<ProcedureEvent> events_;
  // results of the steps
  Vec3 gyro_offset_;
  bool have_gyro_offset_ = false;
  std::array<Vec3, 6> accel_means_{};
  std::array<bool, 6> have_accel_{};
  std::array<Vec3, 3> turns_{};
  std::array<bool, 3> have_turn_{};
  std::vector<Vec3> mag_samples_;
  Vec3 field_accel_, field_mag_;
  bool have_field_ = false;
  Calibration result_;
};

}  // namespace mocap::sensor
