#include "mocap/fusion/attitude_params_table.h"
#include "mocap/common/number.h"

#include <charconv>
#include <stdexcept>

#include "mocap/common/csv.h"

namespace mocap::fusion {
namespace {

struct Entry {
  ParamInfo info;
  double AttitudeParams::*d = nullptr;
  bool AttitudeParams::*b = nullptr;
};

const std::vector<Entry>& Table() {
  static const std::vector<Entry> t = {
      {{"max_gyr", "deg/s", "a gyro component beyond this rejects the sample (out of range)"}, &AttitudeParams::max_gyr},
      {{"max_acc", "m/s^2", "an accelerometer component beyond this rejects the sample (out of range)"}, &AttitudeParams::max_acc},
      {{"tau_acc", "s", "low-pass time constant of the specific force in the gyro frame"}, &AttitudeParams::tau_acc},
      {{"acc_adapt_gyr", "deg/s", "rotation rate that halves the tilt time constant (0 = off)"}, &AttitudeParams::acc_adapt_gyr},
      {{"acc_adapt_acc", "m/s^2", "linear acceleration that doubles the tilt time constant (0 = off)"}, &AttitudeParams::acc_adapt_acc},
      {{"acc_adapt_tau", "s", "smoothing of the rotation rate and linear acceleration for the adaptation"}, &AttitudeParams::acc_adapt_tau},
      {{"acc_butterworth", "bool", "specific force low-pass: second-order Butterworth (else two first-order stages)"}, nullptr, &AttitudeParams::acc_butterworth},
      {{"tau_mag", "s", "heading correction time constant"}, &AttitudeParams::tau_mag},
      {{"saturation_recovery_time", "s", "fast convergence after a saturated gyro sample"}, &AttitudeParams::saturation_recovery_time},
      {{"saturation_tau_acc", "s", "tilt time constant during that recovery"}, &AttitudeParams::saturation_tau_acc},
      {{"saturation_tau_mag", "s", "heading time constant during that recovery"}, &AttitudeParams::saturation_tau_mag},
      {{"bias_estimation", "bool", "estimate the gyro bias"}, nullptr, &AttitudeParams::bias_estimation},
      {{"bias_sigma_init", "deg/s", "initial and maximal bias uncertainty (1 sigma)"}, &AttitudeParams::bias_sigma_init},
      {{"bias_forgetting_time", "s", "time for the bias uncertainty to grow back to bias_sigma_init"}, &AttitudeParams::bias_forgetting_time},
      {{"bias_sigma_motion", "deg/s", "noise of the in-motion bias measurement (0 = off)"}, &AttitudeParams::bias_sigma_motion},
      {{"bias_sigma_heading", "deg/s", "noise of the heading bias measurement (0 = off)"}, &AttitudeParams::bias_sigma_heading},
      {{"bias_sigma_rest", "deg/s", "noise of the at-rest bias measurement"}, &AttitudeParams::bias_sigma_rest},
      {{"bias_clip", "deg/s", "bias estimate limit"}, &AttitudeParams::bias_clip},
      {{"scale_estimation", "bool", "estimate the gyro gain per axis"}, nullptr, &AttitudeParams::scale_estimation},
      {{"scale_sigma_init", "1", "initial and maximal gyro gain uncertainty (fraction, 1 sigma)"}, &AttitudeParams::scale_sigma_init},
      {{"scale_forgetting_time", "s", "time for the gain uncertainty to grow back to scale_sigma_init"}, &AttitudeParams::scale_forgetting_time},
      {{"scale_clip", "1", "gain estimate limit: 1 +- this"}, &AttitudeParams::scale_clip},
      {{"gsens_estimation", "bool", "estimate the gyro's g-sensitivity (rate error per specific force, 3x3)"}, nullptr, &AttitudeParams::gsens_estimation},
      {{"gsens_sigma_init", "deg/s/g", "initial and maximal g-sensitivity uncertainty per element (1 sigma)"}, &AttitudeParams::gsens_sigma_init},
      {{"rest_detection", "bool", "detect rest"}, nullptr, &AttitudeParams::rest_detection},
      {{"rest_th_gyr", "deg/s", "rest: gyro deviation threshold"}, &AttitudeParams::rest_th_gyr},
      {{"rest_th_acc", "m/s^2", "rest: accelerometer deviation threshold (the accelerometer low-passed at 2 Hz)"}, &AttitudeParams::rest_th_acc},
      {{"rest_min_time", "s", "rest: minimum duration"}, &AttitudeParams::rest_min_time},
      {{"rest_filter_tau", "s", "rest: low-pass time constant"}, &AttitudeParams::rest_filter_tau},
      {{"rest_hold", "bool", "hold the attitude at rest (zero-rate update)"}, nullptr, &AttitudeParams::rest_hold},
      {{"mag_rejection", "bool", "reject a disturbed magnetometer"}, nullptr, &AttitudeParams::mag_rejection},
      {{"mag_norm_th", "1", "relative field magnitude threshold"}, &AttitudeParams::mag_norm_th},
      {{"mag_dip_th", "deg", "dip angle threshold"}, &AttitudeParams::mag_dip_th},
      {{"mag_min_undisturbed_time", "s", "undisturbed time before the field is used again"}, &AttitudeParams::mag_min_undisturbed_time},
      {{"mag_ref_tau", "s", "reference field adaptation time constant"}, &AttitudeParams::mag_ref_tau},
      {{"mag_current_tau", "s", "smoothing of the measured magnitude and dip"}, &AttitudeParams::mag_current_tau},
      {{"mag_new_time", "s", "a steady new field becomes the reference after this (moving)"}, &AttitudeParams::mag_new_time},
      {{"mag_new_first_time", "s", "same, before the heading first converged"}, &AttitudeParams::mag_new_first_time},
      {{"mag_new_min_gyr", "deg/s", "'moving' for mag_new_time: gyro rate above this"}, &AttitudeParams::mag_new_min_gyr},
      {{"mag_consistency", "deg", "unexplained heading-innovation change per second that doubles tau_mag (0 = off)"}, &AttitudeParams::mag_consistency},
      {{"mag_heading_th", "deg", "reject a field whose heading disagrees by more (0 = off)"}, &AttitudeParams::mag_heading_th},
      {{"mag_start_time", "s", "the start's heading average ends at the first motion after this long (0 = off)"}, &AttitudeParams::mag_start_time},
  };
  return t;
}

const Entry& Lookup(const std::string& name) {
  for (const auto& e : Table())
    if (e.info.name == name) return e;
  throw std::invalid_argument("unknown attitude parameter '" + name + "'");
}

}  // namespace

const std::vector<ParamInfo>& AttitudeParamInfo() {
  static const std::vector<ParamInfo> v = [] {
    std::vector<ParamInfo> out;
    for (const auto& e : Table()) out.push_back(e.info);
    return out;
  }();
  return v;
}

void SetAttitudeParam(AttitudeParams* p, const std::string& name, const std::string& value) {
  const Entry& e = Lookup(name);
  if (e.b) {
    if (value == "true" || value == "1" || value == "on") p->*e.b = true;
    else if (value == "false" || value == "0" || value == "off") p->*e.b = false;
    else throw std::invalid_argument("attitude." + name + ": '" + value + "' is not a boolean");
    return;
  }
  double v = 0;
  if (!ParseNumber(value, &v))
    throw std::invalid_argument("attitude." + name + ": '" + value + "' is not a number");
  p->*e.d = v;
}

std::string GetAttitudeParam(const AttitudeParams& p, const std::string& name) {
  const Entry& e = Lookup(name);
  if (e.b) return p.*e.b ? "true" : "false";
  return csv::FormatDouble(p.*e.d);
}

std::string DescribeAttitudeParams(const AttitudeParams& p) {
  std::string out;
  for (const auto& e : Table()) {
    std::string line = e.info.name + " = " + GetAttitudeParam(p, e.info.name);
    if (line.size() < 34) line += std::string(34 - line.size(), ' ');
    out += line + " # " + e.info.unit + ": " + e.info.help + "\n";
  }
  return out;
}

}  // namespace mocap::fusion
