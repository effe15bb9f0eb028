#include "mocap/sensor/calibration_procedure.h"

#include <cmath>
#include <cstdio>

namespace mocap::sensor {
namespace {

constexpr double kDeg = M_PI / 180.0;

bool IsAccel(CalStep s) { return s >= CalStep::kAccelPosX && s <= CalStep::kAccelNegZ; }
bool IsTurn(CalStep s) { return s >= CalStep::kGyroTurnX && s <= CalStep::kGyroTurnZ; }
bool IsStatic(CalStep s) { return s == CalStep::kGyroStill || IsAccel(s) || s == CalStep::kField; }
int AccelIndex(CalStep s) { return static_cast<int>(s) - static_cast<int>(CalStep::kAccelPosX); }
int TurnIndex(CalStep s) { return static_cast<int>(s) - static_cast<int>(CalStep::kGyroTurnX); }
Vec3 Axis(int i) { return i == 0 ? Vec3{1, 0, 0} : i == 1 ? Vec3{0, 1, 0} : Vec3{0, 0, 1}; }

std::string AxisName(Vec3 d) {
  int best = 0;
  for (int i = 1; i < 3; ++i)
    if (std::fabs(d[i]) > std::fabs(d[best])) best = i;
  return std::string(d[best] >= 0 ? "+" : "-") + "XYZ"[best];
}

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

const char* CalStepName(CalStep s) {
  switch (s) {
    case CalStep::kGyroStill: return "gyro-null";
    case CalStep::kAccelPosX: return "accel+X";
    case CalStep::kAccelNegX: return "accel-X";
    case CalStep::kAccelPosY: return "accel+Y";
    case CalStep::kAccelNegY: return "accel-Y";
    case CalStep::kAccelPosZ: return "accel+Z";
    case CalStep::kAccelNegZ: return "accel-Z";
    case CalStep::kGyroTurnX: return "turn-X";
    case CalStep::kGyroTurnY: return "turn-Y";
    case CalStep::kGyroTurnZ: return "turn-Z";
    case CalStep::kMagRotate: return "mag-rotate";
    case CalStep::kField: return "field";
  }
  return "?";
}

std::string CalStepPrompt(CalStep s, double turn_deg) {
  switch (s) {
    case CalStep::kGyroStill: return "Put the sensor down on a steady surface and do not touch it.";
    case CalStep::kAccelPosX: return "Turn the sensor X-axis up, hold still.";
    case CalStep::kAccelNegX: return "Turn the sensor X-axis down, hold still.";
    case CalStep::kAccelPosY: return "Turn the sensor Y-axis up, hold still.";
    case CalStep::kAccelNegY: return "Turn the sensor Y-axis down, hold still.";
    case CalStep::kAccelPosZ: return "Turn the sensor Z-axis up, hold still.";
    case CalStep::kAccelNegZ: return "Turn the sensor Z-axis down, hold still.";
    case CalStep::kGyroTurnX:
    case CalStep::kGyroTurnY:
    case CalStep::kGyroTurnZ: {
      const char ax = "XYZ"[static_cast<int>(s) - static_cast<int>(CalStep::kGyroTurnX)];
      return std::string("Hold still, then turn the sensor exactly ") + Fmt("%.0f", turn_deg) +
             " deg about its " + ax + " axis (positive, right-hand rule; against a fixed edge), then hold still.";
    }
    case CalStep::kMagRotate:
      return "Away from metal, rotate the sensor slowly through every direction (all faces up, all headings).";
    case CalStep::kField: return "Put the sensor down where it will be used, away from metal, hold still.";
  }
  return "";
}

CalibrationProcedure::CalibrationProcedure(const ProcedureOptions& o) : opt_(o) {
  result_ = Calibration::Nominal(o.lsb, o.sensor_id);
}

void CalibrationProcedure::Emit(ProcedureEvent::Kind k, std::string text, double progress) {
  events_.push_back({k, opt_.steps[std::min(step_, opt_.steps.size() - 1)], std::move(text), progress});
}

std::vector<ProcedureEvent> CalibrationProcedure::Start() {
  events_.clear();
  if (opt_.steps.empty()) {
    state_ = State::kFailed;
    Emit(ProcedureEvent::kFailed, "no steps");
    return std::move(events_);
  }
  Emit(ProcedureEvent::kPrompt, CalStepPrompt(opt_.steps[0], opt_.turn_angle_deg));
  return std::move(events_);
}

bool CalibrationProcedure::WindowStill() const {
  if (window_.size() < 3 || window_.back().t - window_.front().t < opt_.still_time) return false;
  std::vector<Vec3> g, a;
  for (const auto& s : window_) {
    g.push_back(s.g);
    a.push_back(s.a);
  }
  return Stats(g).rms_dev < opt_.gyro_still_th && Stats(a).rms_dev < opt_.accel_still_th;
}

void CalibrationProcedure::NextStep() {
  ++step_;
  redo_ = 0;
  hinted_ = false;
  capture_.clear();
  window_.clear();
  last_progress_decile_ = -1;
  if (step_ >= opt_.steps.size()) {
    Fit();
    return;
  }
  state_ = State::kWaitStill;
  Emit(ProcedureEvent::kPrompt, CalStepPrompt(opt_.steps[step_], opt_.turn_angle_deg));
}

void CalibrationProcedure::Redo(const std::string& why) {
  if (++redo_ > opt_.max_redo) {
    state_ = State::kFailed;
    Emit(ProcedureEvent::kFailed, std::string(CalStepName(current_step())) + ": " + why + " (too many attempts)");
    return;
  }
  capture_.clear();
  window_.clear();
  turn_integral_ = {};
  last_progress_decile_ = -1;
  state_ = State::kWaitStill;
  Emit(ProcedureEvent::kRedo, why + " -- " + CalStepPrompt(current_step(), opt_.turn_angle_deg));
}

std::vector<ProcedureEvent> CalibrationProcedure::Feed(double t, const RawSample& raw) {
  events_.clear();
  if (state_ == State::kDone || state_ == State::kFailed) return std::move(events_);
  const double dt = std::isfinite(last_t_) ? t - last_t_ : 0.0;
  last_t_ = t;
  Sample s{t, Nominal(raw.gyro, opt_.lsb.gyro), Nominal(raw.accel, opt_.lsb.accel),
           (raw.flags & kRawMagAbsent) ? Vec3{NAN, NAN, NAN} : Nominal(raw.mag, opt_.lsb.mag)};
  window_.push_back(s);
  while (window_.size() > 2 && window_.back().t - window_.front().t > opt_.still_time) window_.pop_front();
  const CalStep step = current_step();
  const bool still = WindowStill();

  if (IsStatic(step)) {
    if (state_ == State::kWaitStill) {
      bool pose_ok = true;
      if (still && IsAccel(step)) {
        // Still, but is it the asked face? If not, the person has not turned it yet: wait, and say
        // once what the sensor shows (no capture, no redo).
        const int k = AccelIndex(step);
        const Vec3 expect = (k % 2 == 0 ? 1.0 : -1.0) * Axis(k / 2);
        Vec3 mean;
        for (const auto& w : window_) mean += w.a;
        const Vec3 dir = Normalized(mean);
        pose_ok = Dot(dir, expect) >= std::cos(opt_.axis_tolerance_deg * kDeg);
        if (!pose_ok && !hinted_) {
          hinted_ = true;
          Emit(ProcedureEvent::kPrompt, "the sensor shows " + AxisName(dir) + " up: " + CalStepPrompt(step, opt_.turn_angle_deg));
        }
      }
      if (still && pose_ok) {
        state_ = State::kCapture;
        phase_start_ = t;
        capture_.clear();
      }
    } else if (state_ == State::kCapture) {
      capture_.push_back(s);
      const double p = std::min(1.0, (t - phase_start_) / opt_.average_time);
      const int decile = static_cast<int>(p * 10);
      if (decile != last_progress_decile_) {
        last_progress_decile_ = decile;
        Emit(ProcedureEvent::kProgress, std::string("averaging ") + CalStepName(step), p);
      }
      if (t - phase_start_ >= opt_.average_time) FinishCapture();
    }
  } else if (IsTurn(step)) {
    const Vec3 w = s.g - gyro_offset_;
    if (state_ == State::kWaitStill) {
      if (still) state_ = State::kWaitMotion;
    } else if (state_ == State::kWaitMotion) {
      if (Norm(w) > 10 * opt_.gyro_still_th) {
        state_ = State::kMoving;
        turn_integral_ = dt * w;
        phase_start_ = t;
        Emit(ProcedureEvent::kProgress, std::string("turning ") + CalStepName(step), 0.0);
      }
    } else if (state_ == State::kMoving || state_ == State::kSettle) {
      turn_integral_ += dt * w;
      if (state_ == State::kMoving && Norm(w) < 3 * opt_.gyro_still_th) state_ = State::kSettle;
      if (state_ == State::kSettle && Norm(w) > 10 * opt_.gyro_still_th) state_ = State::kMoving;
      if (state_ == State::kSettle && still) FinishTurn();
    }
  } else if (step == CalStep::kMagRotate) {
    if (std::isnan(s.m.x)) {
      Redo("this sensor reports no magnetometer");
      return std::move(events_);
    }
    if (state_ == State::kWaitStill) {  // collection starts with the first motion
      if (Norm(s.g - gyro_offset_) > 10 * opt_.gyro_still_th) {
        state_ = State::kCollect;
        phase_start_ = t;
      }
    }
    if (state_ == State::kCollect) {
      mag_samples_.push_back(s.m);
      const double p = std::min(1.0, (t - phase_start_) / opt_.mag_time);
      const int decile = static_cast<int>(p * 10);
      if (decile != last_progress_decile_) {
        last_progress_decile_ = decile;
        Emit(ProcedureEvent::kProgress, "collecting field directions", p);
      }
      if (t - phase_start_ >= opt_.mag_time) FinishMag();
    }
  }
  return std::move(events_);
}

void CalibrationProcedure::FinishCapture() {
  const CalStep step = current_step();
  std::vector<Vec3> g, a, m;
  for (const auto& s : capture_) {
    g.push_back(s.g);
    a.push_back(s.a);
    m.push_back(s.m);
  }
  const CaptureStats sg = Stats(g), sa = Stats(a);
  if (sg.rms_dev > opt_.gyro_still_th || sa.rms_dev > opt_.accel_still_th) {
    Redo("moved while it should be still (gyro " + Fmt("%.3f", sg.rms_dev) + " rad/s, accel " +
         Fmt("%.3f", sa.rms_dev) + " m/s^2 RMS)");
    return;
  }
  if (step == CalStep::kGyroStill) {
    gyro_offset_ = sg.mean;
    have_gyro_offset_ = true;
  } else if (IsAccel(step)) {
    const int k = AccelIndex(step);
    const Vec3 expect = (k % 2 == 0 ? 1.0 : -1.0) * Axis(k / 2);
    const Vec3 dir = Normalized(sa.mean);
    if (Dot(dir, expect) < std::cos(opt_.axis_tolerance_deg * kDeg)) {
      Redo(std::string("expected ") + AxisName(expect) + " up, found " + AxisName(dir) + " up");
      return;
    }
    accel_means_[k] = sa.mean;
    have_accel_[k] = true;
  } else if (step == CalStep::kField) {
    field_accel_ = sa.mean;
    field_mag_ = Stats(m).mean;
    have_field_ = !std::isnan(field_mag_.x);
  }
  Emit(ProcedureEvent::kCaptured, std::string(CalStepName(step)) + " captured (" +
                                      std::to_string(capture_.size()) + " samples)");
  NextStep();
}

void CalibrationProcedure::FinishTurn() {
  const CalStep step = current_step();
  const int i = TurnIndex(step);
  const double angle = opt_.turn_angle_deg * kDeg;
  const double got = Norm(turn_integral_);
  const Vec3 dir = Normalized(turn_integral_);
  if (std::fabs(got / angle - 1.0) > opt_.turn_tolerance) {
    Redo("turned " + Fmt("%.0f", got / kDeg) + " deg, expected " + Fmt("%.0f", opt_.turn_angle_deg));
    return;
  }
  if (Dot(dir, Axis(i)) < std::cos(opt_.axis_tolerance_deg * kDeg)) {
    Redo(std::string("turned about ") + AxisName(dir) + ", expected +" + "XYZ"[i]);
    return;
  }
  turns_[i] = turn_integral_;
  have_turn_[i] = true;
  Emit(ProcedureEvent::kCaptured, std::string(CalStepName(step)) + ": " + Fmt("%.1f", got / kDeg) + " deg integrated");
  NextStep();
}

void CalibrationProcedure::FinishMag() {
  const MagFit fit = opt_.mag_ellipsoid ? FitMagEllipsoid(mag_samples_, opt_.field_strength_uT, opt_.lsb.mag)
                                        : FitMagMinMax(mag_samples_, opt_.lsb.mag);
  if (!fit.problem.empty() || fit.coverage < opt_.min_coverage) {
    const std::string why = !fit.problem.empty()
                                ? fit.problem
                                : "too little rotation coverage (" + Fmt("%.0f", 100 * fit.coverage) +
                                      "% of directions, need " + Fmt("%.0f", 100 * opt_.min_coverage) + "%)";
    // Keep what was collected; collect for another period.
    phase_start_ = last_t_;
    last_progress_decile_ = -1;
    if (++redo_ > opt_.max_redo) {
      state_ = State::kFailed;
      Emit(ProcedureEvent::kFailed, std::string("mag-rotate: ") + why);
      return;
    }
    Emit(ProcedureEvent::kRedo, why + " -- keep rotating through every direction");
    return;
  }
  Emit(ProcedureEvent::kCaptured, "mag-rotate: " + std::to_string(mag_samples_.size()) + " samples, coverage " +
                                      Fmt("%.0f%%", 100 * fit.coverage));
  NextStep();
}

void CalibrationProcedure::Fit() {
  Calibration c = Calibration::Nominal(opt_.lsb, opt_.sensor_id);
  auto q = [&](const std::string& k, const std::string& v) { c.quality[k] = v; };
  if (have_gyro_offset_) {
    c.gyro.offset = gyro_offset_;
    q("gyro_null", "measured");
  }
  if (have_turn_[0] && have_turn_[1] && have_turn_[2]) {
    c.gyro = FitGyroRotations(turns_, opt_.turn_angle_deg * kDeg, gyro_offset_, opt_.lsb.gyro);
    q("gyro_scale", "measured (3 turns)");
  }
  bool all_accel = true;
  for (bool b : have_accel_) all_accel &= b;
  std::string verdict = "good";
  auto worse = [&](const std::string& v) {
    if (v == "poor" || (v == "acceptable" && verdict == "good")) verdict = v;
  };
  if (all_accel) {
    const AccelFit f = FitAccelSixPosition(accel_means_, opt_.gravity, opt_.accel_full_matrix, opt_.lsb.accel);
    c.accel = f.cal;
    q("accel_residual_mps2", Fmt("%.4f", f.residual));
    const double rel = f.residual / opt_.gravity;
    worse(rel < 0.005 ? "good" : rel < 0.02 ? "acceptable" : "poor");
  }
  if (!mag_samples_.empty()) {
    const MagFit f = opt_.mag_ellipsoid ? FitMagEllipsoid(mag_samples_, opt_.field_strength_uT, opt_.lsb.mag)
                                        : FitMagMinMax(mag_samples_, opt_.lsb.mag);
    c.mag = f.cal;
    q("mag_residual_rel", Fmt("%.4f", f.residual));
    q("mag_coverage", Fmt("%.2f", f.coverage));
    // The residual includes the sensor's noise (a low-cost board: ~2% of |B| per sample).
    worse(f.residual < 0.03 && f.coverage >= 0.9 ? "good" : f.residual < 0.06 ? "acceptable" : "poor");
  }
  if (have_field_) {
    const FieldReference fr = MeasureField(c.accel.Apply(field_accel_), c.mag.Apply(field_mag_));
    c.field_strength_uT = fr.strength_uT;
    c.field_dip_deg = fr.dip_deg;
  }
  q("verdict", verdict);
  result_ = c;
  state_ = State::kDone;
  Emit(ProcedureEvent::kFinished, "calibration " + verdict);
}

std::string CalibrationProcedure::Report() const {
  std::string r;
  for (const auto& [k, v] : result_.quality) r += k + " = " + v + "\n";
  if (std::isfinite(result_.field_strength_uT))
    r += "field = " + Fmt("%.2f uT", result_.field_strength_uT) + ", dip " + Fmt("%.2f deg", result_.field_dip_deg) + "\n";
  return r;
}

}  // namespace mocap::sensor
