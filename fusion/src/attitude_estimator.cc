#include "mocap/fusion/attitude_estimator.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "mocap/common/units.h"
#include "mocap/fusion/gauss_newton_filter.h"  // InitialOrientation

namespace mocap::fusion {
namespace {

constexpr double kDeg = M_PI / 180.0;
// The specific force's low-pass and the tilt correction run on the mean of every kTiltEvery
// samples (20 ms at 200 Hz, against the low-pass's 3 s): the same figures as every sample (BROAD
// and the stress suite within 0.001; 8 samples lose up to 0.004 deg of inclination, 16 lose
// 0.004). The groups are the slow update's block in quarters: a sample ends one when
// (block_n + 1) % kTiltEvery == 0.
constexpr int kTiltEvery = 4;
static_assert(AttitudeEstimator::kSlowEvery % kTiltEvery == 0, "the tilt updates divide the slow update's block");
constexpr int kRenormEvery = 16;  // unit-quaternion products drift ~1e-16 per step
// The field's consistency (UpdateMag): per 1 s window, the change of the mean heading innovation
// that the corrections applied and the rotation do not explain, beyond 3 sigma of its noise; a
// rotation explains up to 10 % of the angle turned (the orientation-dependent residue of the
// magnetometer's calibration, the gyro's scale and alignment errors); averaged over 10 s.
constexpr double kConsWindow = 1.0, kConsRotation = 0.1, kConsTau = 10.0;
// The heading row of the bias filter: trusted less as the innovation varies about its 5 s mean
// beyond 1 deg RMS (a field that is not uniform says nothing true about the gyro's bias).
constexpr double kRowTau = 5.0, kRowSigma = 1.0 * M_PI / 180.0;
// The rest test reads the accelerometer through a second-order low-pass at 2 Hz: what a hand, a
// body or a vehicle does to a sensor (below a few Hz) ends rest as before, a machine's or a
// mount's vibration (tens of Hz, 25x down at 10 Hz, 100x at 20 Hz) does not, so a sensor that
// does not turn on a vibrating mount is still at rest for its gyro bias (the gyro decides that it
// does not turn). Stress suite vibration 0.620 -> 0.474 deg (VQF 0.513), tapping 0.514 -> 0.491,
// the other classes and BROAD level (1.797 -> 1.796).
constexpr double kRestAccCutoffHz = 2.0;

// Second-order Butterworth low-pass, cut-off sqrt(2) / (2 pi tau) (DC group delay tau), for a
// sample interval dt: bilinear transform with prewarping.
Butterworth2 ButterworthLowPass(double tau, double dt) {
  const double fc = std::sqrt(2.0) / (2.0 * M_PI * tau);
  const double C = std::tan(M_PI * std::min(fc * dt, 0.45));
  const double D = C * C + std::sqrt(2.0) * C + 1.0;
  const double b0 = C * C / D;
  return {b0, 2.0 * (C * C - 1.0) / D, (1.0 - std::sqrt(2.0) * C + C * C) / D};
}
// Whether an interval is the cached one: intervals from differences of timestamps differ in their
// last bits (BROAD trial 06: 22096 of 56380 samples), and recomputing the coefficients (a tan,
// divisions) for those cost 35 instructions per 9D update there (callgrind: 995 -> 960), the
// block low-pass's another 20.
inline bool SameInterval(double dt, double cached) { return std::fabs(dt - cached) <= 1e-9 * dt; }

// One step of it, direct form I (the coefficients may change between steps without a jump):
// x1, x2 the last two inputs, y1, y2 the last two outputs. T = double or Vec3.
template <typename T>
T Butterworth2Step(const Butterworth2& c, T x, T& x1, T& x2, T& y1, T& y2) {
  const T y = c.b0 * (x + x2 + x1 + x1) - c.a1 * y1 - c.a2 * y2;
  x2 = x1;
  x1 = x;
  y2 = y1;
  y1 = y;
  return y;
}


void Require(bool ok, const char* name, const char* what, double value) {
  if (!ok)
    throw std::invalid_argument(std::string("attitude.") + name + " must be " + what + ", got " +
                                std::to_string(value));
}

// First-order low-pass step with coefficient k in (0, 1].
inline void Lp(double& y, double x, double k) { y += k * (x - y); }
inline void Lp(Vec3& y, Vec3 x, double k) { y += k * (x - y); }

// Rotation about the NED z axis by a (small or large) angle a, radians.
inline Quat RotZ(double a) {
  const double h = 0.5 * a;
  if (std::fabs(h) < 1e-3) {
    const double h2 = h * h;
    return {1.0 - h2 / 2.0, 0, 0, h * (1.0 - h2 / 6.0)};
  }
  return {std::cos(h), 0, 0, std::sin(h)};
}

inline void RowMajor(const Quat& q, double R[9]) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  const double xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z, wx = w * x,
               wy = w * y, wz = w * z;
  R[0] = 1 - 2 * (yy + zz), R[1] = 2 * (xy - wz), R[2] = 2 * (xz + wy);
  R[3] = 2 * (xy + wz), R[4] = 1 - 2 * (xx + zz), R[5] = 2 * (yz - wx);
  R[6] = 2 * (xz - wy), R[7] = 2 * (yz + wx), R[8] = 1 - 2 * (xx + yy);
}

// Solve the symmetric positive definite system S X = B in place (n <= 3, m columns), Cholesky.
void CholeskySolve(double* S, int n, double* B, int m) {
  for (int j = 0; j < n; ++j) {
    double d = S[j * n + j];
    for (int k = 0; k < j; ++k) d -= S[j * n + k] * S[j * n + k];
    d = std::sqrt(d);
    S[j * n + j] = d;
    for (int i = j + 1; i < n; ++i) {
      double v = S[i * n + j];
      for (int k = 0; k < j; ++k) v -= S[i * n + k] * S[j * n + k];
      S[i * n + j] = v / d;
    }
  }
  for (int c = 0; c < m; ++c) {
    for (int i = 0; i < n; ++i) {  // L y = b
      double v = B[i * m + c];
      for (int k = 0; k < i; ++k) v -= S[i * n + k] * B[k * m + c];
      B[i * m + c] = v / S[i * n + i];
    }
    for (int i = n - 1; i >= 0; --i) {  // L^T x = y
      double v = B[i * m + c];
      for (int k = i + 1; k < n; ++k) v -= S[k * n + i] * B[k * m + c];
      B[i * m + c] = v / S[i * n + i];
    }
  }
}

}  // namespace

void AttitudeParams::Validate() const {
  Require(tau_acc >= 0.05 && tau_acc <= 60, "tau_acc", "in [0.05, 60] s", tau_acc);
  Require(max_gyr >= 100 && max_gyr <= 100000, "max_gyr", "in [100, 100000] deg/s", max_gyr);
  Require(max_acc >= 20 && max_acc <= 10000, "max_acc", "in [20, 10000] m/s^2", max_acc);
  Require(acc_adapt_gyr >= 0, "acc_adapt_gyr", ">= 0 deg/s", acc_adapt_gyr);
  Require(acc_adapt_acc >= 0, "acc_adapt_acc", ">= 0 m/s^2", acc_adapt_acc);
  Require(acc_adapt_tau > 0, "acc_adapt_tau", "> 0 s", acc_adapt_tau);
  Require(tau_mag >= 0.05 && tau_mag <= 600, "tau_mag", "in [0.05, 600] s", tau_mag);
  Require(saturation_recovery_time >= 0, "saturation_recovery_time", ">= 0 s", saturation_recovery_time);
  Require(saturation_tau_acc >= 0.05, "saturation_tau_acc", ">= 0.05 s", saturation_tau_acc);
  Require(saturation_tau_mag >= 0.05, "saturation_tau_mag", ">= 0.05 s", saturation_tau_mag);
  Require(bias_sigma_init > 0, "bias_sigma_init", "> 0 deg/s", bias_sigma_init);
  Require(bias_forgetting_time > 0, "bias_forgetting_time", "> 0 s", bias_forgetting_time);
  Require(bias_sigma_motion >= 0, "bias_sigma_motion", ">= 0 deg/s", bias_sigma_motion);
  Require(bias_sigma_heading >= 0, "bias_sigma_heading", ">= 0 deg/s", bias_sigma_heading);
  Require(bias_sigma_rest > 0, "bias_sigma_rest", "> 0 deg/s", bias_sigma_rest);
  Require(bias_clip > 0, "bias_clip", "> 0 deg/s", bias_clip);
  Require(scale_sigma_init > 0 && scale_sigma_init < 0.5, "scale_sigma_init", "in (0, 0.5)", scale_sigma_init);
  Require(scale_forgetting_time > 0, "scale_forgetting_time", "> 0 s", scale_forgetting_time);
  Require(scale_clip > 0 && scale_clip < 0.5, "scale_clip", "in (0, 0.5)", scale_clip);
  Require(gsens_sigma_init > 0 && gsens_sigma_init <= 10, "gsens_sigma_init", "in (0, 10] deg/s/g", gsens_sigma_init);
  Require(rest_th_gyr > 0, "rest_th_gyr", "> 0 deg/s", rest_th_gyr);
  Require(rest_th_acc > 0, "rest_th_acc", "> 0 m/s^2", rest_th_acc);
  Require(rest_min_time >= 0, "rest_min_time", ">= 0 s", rest_min_time);
  Require(rest_filter_tau > 0, "rest_filter_tau", "> 0 s", rest_filter_tau);
  Require(mag_norm_th > 0, "mag_norm_th", "> 0", mag_norm_th);
  Require(mag_dip_th > 0 && mag_dip_th < 90, "mag_dip_th", "in (0, 90) deg", mag_dip_th);
  Require(mag_min_undisturbed_time >= 0, "mag_min_undisturbed_time", ">= 0 s", mag_min_undisturbed_time);
  Require(mag_ref_tau > 0, "mag_ref_tau", "> 0 s", mag_ref_tau);
  Require(mag_current_tau > 0, "mag_current_tau", "> 0 s", mag_current_tau);
  Require(mag_new_time > 0, "mag_new_time", "> 0 s", mag_new_time);
  Require(mag_new_first_time > 0, "mag_new_first_time", "> 0 s", mag_new_first_time);
  Require(mag_new_min_gyr >= 0, "mag_new_min_gyr", ">= 0 deg/s", mag_new_min_gyr);
  Require(mag_heading_th >= 0 && mag_heading_th < 180, "mag_heading_th", "in [0, 180) deg", mag_heading_th);
  Require(mag_consistency >= 0 && mag_consistency < 90, "mag_consistency", "in [0, 90) deg", mag_consistency);
  Require(mag_start_time >= 0, "mag_start_time", ">= 0 s", mag_start_time);
}

AttitudeEstimator::AttitudeEstimator(const AttitudeParams& params) : params_(params) {
  params_.Validate();
  const double d2 = kDeg * kDeg;
  bias_var_init_ = params_.bias_sigma_init * params_.bias_sigma_init * d2;
  bias_var_motion_ = params_.bias_sigma_motion * params_.bias_sigma_motion * d2;
  bias_var_heading_ = params_.bias_sigma_heading * params_.bias_sigma_heading * d2;
  bias_var_rest_ = params_.bias_sigma_rest * params_.bias_sigma_rest * d2;
  bias_clip_ = params_.bias_clip * kDeg;
  scale_var_init_ = params_.scale_sigma_init * params_.scale_sigma_init;
  {
    const double g = params_.gsens_sigma_init * kDeg / kGravity;  // rad/s per m/s^2
    gsens_var_init_ = g * g;
    gsens_clip_ = 10.0 * g;  // 10 sigma of the prior: a bound on a runaway fit, not a tuned limit
  }
  acc_adapt_gyr_ = params_.acc_adapt_gyr * kDeg;
  max_gyr_ = params_.max_gyr * kDeg;
  acc_adapt_acc_ = params_.acc_adapt_acc;
  rest_th_gyr2_ = params_.rest_th_gyr * params_.rest_th_gyr * d2;
  rest_th_acc2_ = params_.rest_th_acc * params_.rest_th_acc;
  mag_cos_dip_th_ = std::cos(params_.mag_dip_th * kDeg);
  mag_new_min_gyr2_ = params_.mag_new_min_gyr * params_.mag_new_min_gyr * d2;
  mag_heading_th_ = params_.mag_heading_th * kDeg;
  mag_consistency_ = params_.mag_consistency * kDeg;
  Reset();
}

void AttitudeEstimator::Reset() {
  s_ = AttitudeState{};
  s_.gain = {1, 1, 1};
  for (int i = 0; i < 6; ++i) s_.P[7 * i] = i < 3 ? bias_var_init_ : scale_var_init_;
  s_.G = Mat3{{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}};
  for (int i = 0; i < 4; ++i) s_.gs_P[5 * i] = i == 0 ? bias_var_init_ : gsens_var_init_;
  s_.tau_eff = params_.tau_acc;
  s_.c_dt = -1;
  s_.mag_ref_c = 1.0;
  s_.mag_on_home = true;
  s_.cons_k_factor = 1.0;
  flags_ = kFlagInitialising;
}

void AttitudeEstimator::SetBias(Vec3 bias, double sigma) {
  s_.bias = bias;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 6; ++j) s_.P[6 * i + j] = s_.P[6 * j + i] = 0.0;
    s_.P[7 * i] = sigma * sigma;
  }
}

double AttitudeEstimator::bias_sigma() const { return std::sqrt(s_.P[0] + s_.P[7] + s_.P[14]); }

void AttitudeEstimator::Initialise(Vec3 acc, Vec3 mag, bool use_mag) {
  // TRIAD from the first sample; the tilt low-pass starts from this sample in I.
  s_.q_IB = InitialOrientation(acc, use_mag ? mag : Vec3{NAN, NAN, NAN});
  s_.q_tilt = Quat::Identity();
  s_.q_heading = Quat::Identity();
  s_.acc_lp1 = s_.acc_lp2 = Rotate(s_.q_IB, acc);
  RowMajor(s_.q_IB, s_.R_lp1);
  std::copy(s_.R_lp1, s_.R_lp1 + 9, s_.R_lp2);
  s_.rest_gyr_lp = {};
  s_.rest_acc_lp = acc;
  s_.ra_x1 = s_.ra_x2 = s_.ra_y1 = s_.ra_y2 = acc;
  s_.initialised = true;
  flags_ = kFlagInitialising | (use_mag ? 0u : static_cast<uint32_t>(kFlag6D));
}

void AttitudeEstimator::Coefficients(double dt) {
  // Recomputed only when dt changes (constant-rate streams pay this once).
  s_.c_dt = dt;
  // The rest test runs on the tilt groups' means: its coefficients are for kTiltEvery samples.
  const double dg = kTiltEvery * dt;
  s_.c_k_rest = dg / (params_.rest_filter_tau + dg);
  s_.c_k_mag = dt / (params_.tau_mag + dt);
  s_.c_k_row = dt / (kRowTau + dt);
  s_.c_rest_bw = ButterworthLowPass(std::sqrt(2.0) / (2.0 * M_PI * kRestAccCutoffHz), dg);
}

void AttitudeEstimator::UpdateRest(Vec3 gyr_sum, Vec3 acc_sum, double T) {
  // On the means of a tilt group (kTiltEvery samples, T seconds): the thresholds are far above a
  // mean's noise (2 deg/s against ~0.1), the pre-filter's 2 Hz far below the groups' rate.
  constexpr double kInv = 1.0 / kTiltEvery;
  const Vec3 gyr = kInv * gyr_sum, acc_raw = kInv * acc_sum;
  // The accelerometer through the rest test's pre-filter.
  const Vec3 acc = Butterworth2Step(s_.c_rest_bw, acc_raw, s_.ra_x1, s_.ra_x2, s_.ra_y1, s_.ra_y2);
  const double k = s_.c_k_rest;
  Lp(s_.rest_gyr_lp, gyr, k);
  Lp(s_.rest_acc_lp, acc, k);
  const Vec3 dg = gyr - s_.rest_gyr_lp;
  const Vec3 da = acc - s_.rest_acc_lp;
  // Also |low-passed gyro| within the bias range: a steady rotation about the vertical keeps both
  // deviations small but is not rest.
  const bool still = Dot(dg, dg) < rest_th_gyr2_ && Dot(da, da) < rest_th_acc2_ &&
                     Dot(s_.rest_gyr_lp, s_.rest_gyr_lp) < bias_clip_ * bias_clip_;
  if (!still) {
    EndRest();
    return;
  }
  s_.rest_time += T;
  s_.rest = s_.rest_time >= params_.rest_min_time;
  // The bias at rest is the mean of the gyro since it became still, not the low-pass, which still
  // holds the motion before (a slowing turn ends with a tail of a few deg/s in it).
  s_.rest_gyr_sum += gyr_sum;
  s_.rest_acc_sum += acc_sum;
  s_.rest_gyr_n += kTiltEvery;
}

void AttitudeEstimator::EndRest() {
  s_.rest = false;
  s_.rest_time = 0.0;
  s_.rest_gyr_sum = s_.rest_acc_sum = {};
  s_.rest_gyr_n = 0.0;
}

// Kalman update of x = [bias, gain] (6 states) with M measurements z = H (x_true - x) + v,
// var(v) = r. M is a template parameter so that every loop has fixed bounds.
namespace {
template <int M>
void KalmanUpdate6(double* P, const double* H, const double* z, const double* r, Vec3* bias, Vec3* gain) {
  double PHt[6 * M];  // P H^T
  for (int i = 0; i < 6; ++i)
    for (int m = 0; m < M; ++m) {
      double v = 0;
      for (int j = 0; j < 6; ++j) v += P[6 * i + j] * H[6 * m + j];
      PHt[M * i + m] = v;
    }
  double S[M * M];  // H P H^T + r I
  for (int a = 0; a < M; ++a)
    for (int b = 0; b < M; ++b) {
      double v = a == b ? r[a] : 0.0;
      for (int j = 0; j < 6; ++j) v += H[6 * a + j] * PHt[M * j + b];
      S[M * a + b] = v;
    }
  double Kt[M * 6];  // K^T = S^-1 (H P)
  for (int m = 0; m < M; ++m)
    for (int i = 0; i < 6; ++i) Kt[6 * m + i] = PHt[M * i + m];
  CholeskySolve(S, M, Kt, 6);
  double dx[6] = {0, 0, 0, 0, 0, 0};
  for (int i = 0; i < 6; ++i)
    for (int m = 0; m < M; ++m) dx[i] += Kt[6 * m + i] * z[m];
  *bias += Vec3{dx[0], dx[1], dx[2]};
  *gain += Vec3{dx[3], dx[4], dx[5]};
  for (int i = 0; i < 6; ++i)  // P -= K (H P)
    for (int j = 0; j < 6; ++j) {
      double v = 0;
      for (int m = 0; m < M; ++m) v += Kt[6 * m + i] * PHt[M * j + m];
      P[6 * i + j] -= v;
    }
}
}  // namespace

namespace {
// The horizontal field (x, y) in N: the tilt-frame field turned by the heading q_heading = (c, 0, 0, s)
// (cos(d) = c^2 - s^2, sin(d) = 2cs).
inline void FieldInN(const Quat& qh, Vec3 m_T, double* nx, double* ny) {
  const double cd = qh.w * qh.w - qh.z * qh.z, sd = 2.0 * qh.w * qh.z;
  *nx = cd * m_T.x - sd * m_T.y;
  *ny = sd * m_T.x + cd * m_T.y;
}

}  // namespace

void AttitudeEstimator::SlowUpdate() {
  const double T = s_.block_dt;
  if (s_.mag_ref_valid && s_.block_mag_n > 0) MagDisturbance(s_.block_gyr_last, T);
  s_.block_mag_n = 0;
  const double inv_n = 1.0 / s_.block_n;
  // Tilt time-constant adaptation from the block's RMS rotation rate and linear acceleration.
  {
    const double w2 = s_.block_w2 * inv_n, a2 = s_.block_a2 * inv_n;
    const double k = T / (params_.acc_adapt_tau + T);
    Lp(s_.act_gyr2, w2, k);
    Lp(s_.act_acc2, a2, k);
    double tau = params_.tau_acc;
    if (acc_adapt_acc_ > 0) tau *= 1.0 + std::sqrt(s_.act_acc2) / acc_adapt_acc_;
    if (acc_adapt_gyr_ > 0) tau /= 1.0 + std::sqrt(s_.act_gyr2) / acc_adapt_gyr_;
    s_.tau_eff = tau;
  }
  // Low-pass of the block means of R_IB and R_IB diag(u), matched to the tilt low-pass (two stages
  // of tau/2) so that they describe the same, delayed, past as the correction does.
  const bool starting = s_.acc_time < params_.tau_acc;
  const double k = starting ? T / s_.acc_time : T / (0.5 * s_.tau_eff + T);
  double Rm[9], RUm[9];
  RowMajor(Normalized(s_.block_q), Rm);
  const Vec3 um = inv_n * s_.block_u;
  for (int r = 0; r < 3; ++r) {
    RUm[3 * r] = Rm[3 * r] * um.x;
    RUm[3 * r + 1] = Rm[3 * r + 1] * um.y;
    RUm[3 * r + 2] = Rm[3 * r + 2] * um.z;
  }
  if (params_.acc_butterworth && !starting) {
    // The same Butterworth as the tilt's, at the block rate (direct form I).
    const double tau = s_.recovery_time > 0 ? std::min(s_.tau_eff, params_.saturation_tau_acc) : s_.tau_eff;
    if (tau != s_.bwb_tau || !SameInterval(T, s_.bwb_dt)) {  // cached for (tau, T)
      s_.bwb = ButterworthLowPass(tau, T);
      s_.bwb_tau = tau;
      s_.bwb_dt = T;
    }
    const Butterworth2& c = s_.bwb;
    auto step = [&](double x, double& y1, double& x1, double& x2, double& y2) { Butterworth2Step(c, x, x1, x2, y1, y2); };
    for (int i = 0; i < 9; ++i) {
      if (!s_.R_bw_started) {
        s_.R_x1[i] = s_.R_x2[i] = s_.R_y2[i] = s_.R_lp2[i];
        s_.RU_x1[i] = s_.RU_x2[i] = s_.RU_y2[i] = s_.RU_lp2[i];
      }
      step(Rm[i], s_.R_lp2[i], s_.R_x1[i], s_.R_x2[i], s_.R_y2[i]);
      step(RUm[i], s_.RU_lp2[i], s_.RU_x1[i], s_.RU_x2[i], s_.RU_y2[i]);
    }
    s_.R_bw_started = true;
  } else {
    for (int i = 0; i < 9; ++i) {
      Lp(s_.R_lp1[i], Rm[i], k);
      Lp(s_.RU_lp1[i], RUm[i], k);
      if (starting) {
        s_.R_lp2[i] = s_.R_lp1[i];
        s_.RU_lp2[i] = s_.RU_lp1[i];
      } else {
        Lp(s_.R_lp2[i], s_.R_lp1[i], k);
        Lp(s_.RU_lp2[i], s_.RU_lp1[i], k);
      }
    }
  }

  if (params_.bias_estimation) {
    // Prediction: uncertainty grows back toward its initial value (bias and gain drift).
    const double gb = bias_var_init_ / params_.bias_forgetting_time * T;
    const double gs = scale_var_init_ / params_.scale_forgetting_time * T;
    for (int i = 0; i < 3; ++i) {
      s_.P[7 * i] = std::min(s_.P[7 * i] + gb, bias_var_init_);
      s_.P[7 * (i + 3)] = std::min(s_.P[7 * (i + 3)] + gs, scale_var_init_);
    }
    if (s_.rest) {
      // z = the gyro's mean since it became still - (bias + G f) at the mean specific force f
      // (G refitted with this rest first), H = [I 0].
      const double H[18] = {1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0};
      const double inv = 1.0 / s_.rest_gyr_n;
      const Vec3 g_mean = inv * s_.rest_gyr_sum;
      Vec3 e = g_mean - s_.bias;
      if (params_.gsens_estimation) {
        const Vec3 f_mean = inv * s_.rest_acc_sum;
        GsensUpdate(g_mean, f_mean, T);
        e = e - s_.G * f_mean;
      }
      const double z[3] = {e.x, e.y, e.z};
      const double r[3] = {bias_var_rest_ / T, bias_var_rest_ / T, bias_var_rest_ / T};
      KalmanUpdate6<3>(s_.P, H, z, r, &s_.bias, &s_.gain);
    } else if (bias_var_motion_ > 0 && s_.acc_time > params_.tau_acc + 2.0 * s_.tau_eff && s_.recovery_time <= 0) {
      // In motion, once the tilt has settled from its start (before that, its convergence would
      // read as bias). The tilt correction rate -c/T measures, in the tilt frame's horizontal
      // plane, the error of the rate the integration used: e = (b_true - b) - diag(u) (gain_true -
      // gain) / gain, seen through the low-passed rotation. While the field is trusted, the heading
      // correction rate measures the vertical component the same way (row 2).
      double Rt[9];
      RowMajor(s_.q_tilt, Rt);
      double H[18];
      for (int m = 0; m < 3; ++m)
        for (int j = 0; j < 3; ++j) {
          double hb = 0, hs = 0;
          for (int l = 0; l < 3; ++l) {
            hb += Rt[3 * m + l] * s_.R_lp2[3 * l + j];
            hs += Rt[3 * m + l] * s_.RU_lp2[3 * l + j];
          }
          H[6 * m + j] = hb;
          H[6 * m + 3 + j] = params_.scale_estimation ? -hs : 0.0;
        }
      const double z[3] = {-s_.block_c[0] / T, -s_.block_c[1] / T, -s_.block_heading / T};
      // The tilt corrections answer a change of the bias only through the tilt low-pass, a delay
      // of tau: a bias loop faster than that overshoots and rings (shaken from the start, with
      // the bias still uncertain, it diverged). The measurement is weighted so that one update
      // moves the bias by at most T / (2 tau) of the innovation: the loop's time constant is at
      // least twice the filter's delay. (Neutral on BROAD and the stress suite.)
      const double g = std::min(1.0, T / (2.0 * s_.tau_eff));
      const double pmax = std::max({s_.P[0], s_.P[7], s_.P[14]});
      double rm = std::max(bias_var_motion_ / T, pmax * (1.0 / g - 1.0));
      const double rh = bias_var_heading_ / T * (1.0 + s_.mag_e2_lp / (kRowSigma * kRowSigma));
      const double r[3] = {rm, rm, rh};
      // The heading row only in steady state: the field trusted without a break for tau_mag (the
      // correction is not still recovering from a disturbance or the start), and the innovation
      // within 3 sigma of what the bias uncertainty and the measurement noise allow.
      bool heading = bias_var_heading_ > 0 && s_.block_heading_n == s_.block_n &&
                     s_.mag_undisturbed_time > params_.tau_mag &&
                     s_.mag_heading_gain_n * s_.c_dt > params_.tau_mag;
      if (heading) {
        double hph = r[2];
        for (int i = 0; i < 6; ++i)
          for (int j = 0; j < 6; ++j) hph += H[12 + i] * s_.P[6 * i + j] * H[12 + j];
        heading = z[2] * z[2] < 9.0 * hph;
      }
      if (heading) {
        KalmanUpdate6<3>(s_.P, H, z, r, &s_.bias, &s_.gain);
      } else {
        KalmanUpdate6<2>(s_.P, H, z, r, &s_.bias, &s_.gain);
      }
    }
    s_.bias.x = std::clamp(s_.bias.x, -bias_clip_, bias_clip_);
    s_.bias.y = std::clamp(s_.bias.y, -bias_clip_, bias_clip_);
    s_.bias.z = std::clamp(s_.bias.z, -bias_clip_, bias_clip_);
    const double lo = 1.0 - params_.scale_clip, hi = 1.0 + params_.scale_clip;
    s_.gain.x = std::clamp(s_.gain.x, lo, hi);
    s_.gain.y = std::clamp(s_.gain.y, lo, hi);
    s_.gain.z = std::clamp(s_.gain.z, lo, hi);
  }
  s_.block_n = 0;
  s_.block_dt = 0;
  s_.block_q = Quat{0, 0, 0, 0};
  s_.block_u = {};
  s_.block_c[0] = s_.block_c[1] = 0;
  s_.block_heading = 0;
  s_.block_heading_n = 0;
  s_.block_w2 = s_.block_a2 = 0;
}

void AttitudeEstimator::GsensUpdate(Vec3 gyr_mean, Vec3 f, double T) {
  // Recursive least squares (a Kalman filter of constant states) of gyr_mean[j] = c[j] + G[j] . f
  // for the three axes at once: one regressor x = (1, f), one covariance. The intercept c forgets
  // like the bias, G like the gain; the measurement noise is the bias filter's at rest.
  double* P = s_.gs_P;
  P[0] = std::min(P[0] + bias_var_init_ / params_.bias_forgetting_time * T, bias_var_init_);
  const double gg = gsens_var_init_ / params_.scale_forgetting_time * T;
  for (int i = 1; i < 4; ++i) P[5 * i] = std::min(P[5 * i] + gg, gsens_var_init_);
  const double x[4] = {1.0, f.x, f.y, f.z};
  double Px[4];
  for (int i = 0; i < 4; ++i) Px[i] = P[4 * i] * x[0] + P[4 * i + 1] * x[1] + P[4 * i + 2] * x[2] + P[4 * i + 3] * x[3];
  const double s = bias_var_rest_ / T + Px[0] * x[0] + Px[1] * x[1] + Px[2] * x[2] + Px[3] * x[3];
  const double is = 1.0 / s;
  const double g[3] = {gyr_mean.x, gyr_mean.y, gyr_mean.z};
  for (int j = 0; j < 3; ++j) {
    double* Gj = s_.G.m[j];
    const double e = g[j] - s_.gs_c[j] - (Gj[0] * f.x + Gj[1] * f.y + Gj[2] * f.z);
    const double k = e * is;
    s_.gs_c[j] += Px[0] * k;
    for (int i = 0; i < 3; ++i) Gj[i] = std::clamp(Gj[i] + Px[i + 1] * k, -gsens_clip_, gsens_clip_);
  }
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) P[4 * i + j] -= Px[i] * Px[j] * is;
}

void AttitudeEstimator::UpdateMag(Vec3 mag, Vec3 gyr, double dt) {
  // Per sample: the heading correction. The disturbance test (magnitude, dip, candidate field) runs
  // every kSlowEvery samples on the latest sample, in MagDisturbance(); a disturbance is therefore
  // seen within kSlowEvery samples, during which the heading moves by at most
  // kSlowEvery * dt / tau_mag of the error (16 * 0.01 s / 8 s = 2%).
  const Quat q_TB = s_.q_tilt * s_.q_IB;
  const Vec3 m_T = Rotate(q_TB, mag);  // tilt-corrected, before the heading correction
  s_.mag_last_T = m_T;
  s_.mag_time += dt;
  if (!s_.mag_ref_valid) {
    MagDisturbance(gyr, dt);
  }
  if (s_.mag_disturbed) {
    s_.mag_undisturbed_time = 0.0;
    flags_ |= kFlagMagDisturbed;
    return;
  }
  s_.mag_undisturbed_time += dt;
  if (s_.mag_undisturbed_time < params_.mag_min_undisturbed_time &&
      s_.mag_time > params_.mag_min_undisturbed_time)
    return;
  // Heading error in NED: the horizontal field should point north (+x).
  const Quat& qh = s_.q_heading;
  double nx0, ny0;
  FieldInN(qh, m_T, &nx0, &ny0);
  // ... relative to the direction the reference is held to (north unless re-referenced)
  const double nx = s_.mag_ref_c * nx0 + s_.mag_ref_s * ny0, ny = s_.mag_ref_c * ny0 - s_.mag_ref_s * nx0;
  // atan2 only for large errors: for |ny/nx| < 0.4 (22 deg) the odd series of atan to x^9 is
  // exact to x^11/11 < 4e-6 rad, and odd, so it adds no bias to the heading.
  double err;
  if (nx > 0 && std::fabs(ny) < 0.4 * nx) {
    const double x = ny / nx, x2 = x * x;
    err = x * (1.0 + x2 * (-1.0 / 3 + x2 * (1.0 / 5 + x2 * (-1.0 / 7 + x2 * (1.0 / 9)))));
  } else {
    err = std::atan2(ny, nx);
  }
  if (mag_heading_th_ > 0 && s_.mag_heading_gain_n * dt > params_.tau_mag && std::fabs(err) > mag_heading_th_) {
    flags_ |= kFlagMagDisturbed;
    return;
  }
  // First-order heading correction. At start the running mean of the heading errors, restarted at
  // the end of the tilt's start phase: a tilt error before it (x tan(dip)) would stay in the mean.
  if (s_.acc_time < params_.tau_acc) {
    s_.mag_start_n += 1.0;  // mean over the tilt start phase
  } else if (s_.mag_start_n > 0) {
    // Tilt settled: the heading mean starts again, the start-phase mean counting as a quarter of
    // its samples (a full restart would jump to the next single, noisy sample).
    s_.mag_heading_gain_n = 0.25 * s_.mag_start_n;
    s_.mag_start_n = 0;
  }
  // A start that has a heading from standing ends its average at the first motion
  // (mag_start_time): the sensor turning faster than mag_new_min_gyr.
  if (params_.mag_start_time > 0 && s_.mag_heading_gain_n * dt <= params_.tau_mag) {
    s_.mag_start_time += dt;
    if (s_.mag_start_time >= params_.mag_start_time && Dot(gyr, gyr) > mag_new_min_gyr2_) {
      s_.mag_heading_gain_n = params_.tau_mag / dt;
      s_.mag_start_n = 0;
    }
  }
  s_.mag_heading_gain_n += 1.0;
  // A field whose direction changes from place to place (steel, a building, a lab's floor) shows
  // as a heading innovation that moves while the sensor is carried, more than the rotation and
  // the corrections explain; a uniform field's moves only with the rotation (the calibration's
  // residue) and the gyro's drift. The correction slows with the unexplained part: the heading
  // then rests on the gyro, and 9D does not become worse than 6D.
  if (s_.mag_undisturbed_time <= params_.mag_min_undisturbed_time + dt) {
    // back from a disturbance: the heading error it left is an offset, not variation
    s_.mag_e_lp = err;
    s_.cons_sum = s_.cons_sum2 = s_.cons_n = s_.cons_corr = s_.cons_rot = s_.cons_time = 0.0;
    s_.cons_prev_valid = false;
  } else {
    const double kc = s_.c_k_row, d = err - s_.mag_e_lp;
    Lp(s_.mag_e_lp, err, kc);
    Lp(s_.mag_e2_lp, d * d, kc);
  }
  s_.cons_sum += err;
  s_.cons_sum2 += err * err;
  s_.cons_n += 1.0;
  s_.cons_rot += std::sqrt(Dot(gyr, gyr)) * dt;
  s_.cons_time += dt;
  if (s_.cons_time >= kConsWindow) {
    const double mean = s_.cons_sum / s_.cons_n;
    const double var = std::max(0.0, s_.cons_sum2 / s_.cons_n - mean * mean);
    if (s_.cons_prev_valid) {
      const double change = std::fabs(mean - s_.cons_prev_mean + s_.cons_corr);
      const double allowed = kConsRotation * s_.cons_rot + 3.0 * std::sqrt(2.0 * var / s_.cons_n);
      const double u = std::max(0.0, change - allowed);
      Lp(s_.cons_u2, u * u, s_.cons_time / (kConsTau + s_.cons_time));
      if (mag_consistency_ > 0) s_.cons_k_factor = 1.0 / (1.0 + s_.cons_u2 / (mag_consistency_ * mag_consistency_));
    }
    s_.cons_prev_mean = mean;
    s_.cons_prev_valid = true;
    s_.cons_sum = s_.cons_sum2 = s_.cons_n = s_.cons_corr = s_.cons_rot = s_.cons_time = 0.0;
  }
  const double k_mag = s_.c_k_mag * s_.cons_k_factor;
  // max(k_mag, 1 / gain_n) without the division once the start's average has grown past tau_mag
  double k = s_.mag_heading_gain_n * k_mag < 1.0 ? 1.0 / s_.mag_heading_gain_n : k_mag;
  if (s_.recovery_time > 0) k = std::max(k, dt / (params_.saturation_tau_mag + dt));
  s_.block_heading += -k * err;
  s_.cons_corr += k * err;
  ++s_.block_heading_n;
  // q_heading has only w and z: the product with a z rotation is a 2D rotation of (w, z).
  const Quat r = RotZ(-k * err);
  s_.q_heading = {r.w * qh.w - r.z * qh.z, 0.0, 0.0, r.w * qh.z + r.z * qh.w};
}

void AttitudeEstimator::MagDisturbance(Vec3 gyr, double dt) {
  const Vec3 m_T = s_.mag_last_T;
  const double h2 = m_T.x * m_T.x + m_T.y * m_T.y;
  const double n = std::sqrt(h2 + m_T.z * m_T.z);
  const double hu = std::sqrt(h2) / n, zu = m_T.z / n;  // unit (horizontal, down) parts
  if (!s_.mag_ref_valid) {
    s_.mag_norm_ref = s_.mag_norm_cur = s_.mag_norm_cand = n;
    s_.mag_dip_cos_ref = s_.mag_h_cur = s_.mag_h_cand = hu;
    s_.mag_dip_sin_ref = s_.mag_z_cur = s_.mag_z_cand = zu;
    s_.mag_ref_valid = true;
    s_.mag_disturbed = false;
    return;
  }
  const double k_cur = dt / (params_.mag_current_tau + dt);
  Lp(s_.mag_norm_cur, n, k_cur);
  Lp(s_.mag_h_cur, hu, k_cur);
  Lp(s_.mag_z_cur, zu, k_cur);
  if (!params_.mag_rejection) {
    s_.mag_disturbed = false;
    return;
  }
  // Off a reference: magnitude beyond mag_norm_th, or the angle between the (h, z) directions
  // beyond mag_dip_th (the stored directions are close to unit; renormalised here).
  // During a saturation recovery the tilt is known to be wrong, so the dip (measured in the tilt
  // frame) says nothing about the field: only the orientation-independent magnitude is tested.
  const bool recovering = s_.recovery_time > 0;
  auto off = [&](double norm_a, double h_a, double z_a, double norm_b, double h_b, double z_b) {
    if (std::fabs(norm_a - norm_b) > params_.mag_norm_th * norm_b) return true;
    if (recovering) return false;
    const double c = h_a * h_b + z_a * z_b;
    return c < mag_cos_dip_th_ * std::sqrt((h_a * h_a + z_a * z_a) * (h_b * h_b + z_b * z_b));
  };
  bool disturbed = off(s_.mag_norm_cur, s_.mag_h_cur, s_.mag_z_cur, s_.mag_norm_ref, s_.mag_dip_cos_ref,
                       s_.mag_dip_sin_ref);
  const double k_ref = dt / (params_.mag_ref_tau + dt);
  if (disturbed && !s_.mag_on_home &&
      !off(s_.mag_norm_cur, s_.mag_h_cur, s_.mag_z_cur, s_.mag_home_norm, s_.mag_home_h, s_.mag_home_z)) {
    // Back in the home field: north again (the heading returns to it with tau_mag).
    s_.mag_norm_ref = s_.mag_home_norm;
    s_.mag_dip_cos_ref = s_.mag_home_h;
    s_.mag_dip_sin_ref = s_.mag_home_z;
    s_.mag_ref_c = 1.0;
    s_.mag_ref_s = 0.0;
    s_.mag_on_home = true;
    disturbed = false;
  }
  if (disturbed) {
    // A new, steady field while moving becomes the reference after mag_new_time.
    // The candidate's horizontal direction in N (the heading meanwhile rests on the gyro).
    double dx, dy;
    FieldInN(s_.q_heading, m_T, &dx, &dy);
    const double dn = std::hypot(dx, dy);
    if (off(s_.mag_norm_cur, s_.mag_h_cur, s_.mag_z_cur, s_.mag_norm_cand, s_.mag_h_cand, s_.mag_z_cand)) {
      s_.mag_norm_cand = s_.mag_norm_cur;
      s_.mag_h_cand = s_.mag_h_cur;
      s_.mag_z_cand = s_.mag_z_cur;
      s_.mag_cand_time = 0.0;
      s_.mag_cand_dx = dn > 0 ? dx / dn : 1.0;
      s_.mag_cand_dy = dn > 0 ? dy / dn : 0.0;
    } else {
      Lp(s_.mag_norm_cand, s_.mag_norm_cur, k_ref);
      Lp(s_.mag_h_cand, s_.mag_h_cur, k_ref);
      Lp(s_.mag_z_cand, s_.mag_z_cur, k_ref);
      if (dn > 0) {  // mean over the time it stood (a running mean up to mag_ref_tau)
        const double km = std::max(k_ref, dt / std::max(s_.mag_cand_time, dt));
        Lp(s_.mag_cand_dx, dx / dn, km);
        Lp(s_.mag_cand_dy, dy / dn, km);
      }
      if (Dot(gyr, gyr) > mag_new_min_gyr2_) s_.mag_cand_time += dt;
      const bool converged = s_.mag_heading_gain_n * s_.c_dt > params_.tau_mag;
      const double need = converged ? params_.mag_new_time : params_.mag_new_first_time;
      if (s_.mag_cand_time >= need) {
        if (converged) {
          // The heading has converged: the new field is held to the direction it has now, so the
          // heading goes on from the gyro instead of turning to it (a magnet on the table, a
          // field that turns with the place: it is not north). The first reference stays home.
          if (s_.mag_on_home) {
            s_.mag_home_norm = s_.mag_norm_ref;
            s_.mag_home_h = s_.mag_dip_cos_ref;
            s_.mag_home_z = s_.mag_dip_sin_ref;
          }
          const double h = std::hypot(s_.mag_cand_dx, s_.mag_cand_dy);
          if (h > 0) {
            s_.mag_ref_c = s_.mag_cand_dx / h;
            s_.mag_ref_s = s_.mag_cand_dy / h;
            s_.mag_on_home = false;
          }
        }
        s_.mag_norm_ref = s_.mag_norm_cand;
        s_.mag_dip_cos_ref = s_.mag_h_cand;
        s_.mag_dip_sin_ref = s_.mag_z_cand;
        s_.mag_cand_time = 0.0;
        s_.mag_undisturbed_time = params_.mag_min_undisturbed_time;
        disturbed = false;
      }
    }
  } else {
    // The reference follows slow, undisturbed changes (running mean at start).
    const double k = s_.mag_time < params_.mag_ref_tau ? std::min(1.0, dt / s_.mag_time) : k_ref;
    Lp(s_.mag_norm_ref, s_.mag_norm_cur, k);
    Lp(s_.mag_dip_cos_ref, s_.mag_h_cur, k);
    Lp(s_.mag_dip_sin_ref, s_.mag_z_cur, k);
    s_.mag_norm_cand = s_.mag_norm_cur;
    s_.mag_h_cand = s_.mag_h_cur;
    s_.mag_z_cand = s_.mag_z_cur;
    s_.mag_cand_time = 0.0;
  }
  s_.mag_disturbed = disturbed;
}

void AttitudeEstimator::Update(Vec3 gyr, Vec3 acc, Vec3 mag, double dt) {
  const double an2 = Dot(acc, acc);
  // One test for the six first: a NaN or an infinity makes the sum NaN or infinite, and a sum of
  // finite numbers is finite unless it overflows (then the range test below rejects the sample).
  const bool finite = std::isfinite(gyr.x + gyr.y + gyr.z + an2) || (IsFinite(gyr) && IsFinite(acc));
  if (!finite || !(an2 > 0)) {
    ++s_.skipped;
    flags_ = kFlagSkipped;
    return;
  }
  if (std::max({std::fabs(gyr.x), std::fabs(gyr.y), std::fabs(gyr.z)}) > max_gyr_ ||
      std::max({std::fabs(acc.x), std::fabs(acc.y), std::fabs(acc.z)}) > params_.max_acc) {
    ++s_.skipped;
    flags_ = kFlagSkipped | kFlagOutOfRange;
    return;
  }
  const double mn2 = Dot(mag, mag);
  const bool use_mag = mn2 > 0 && std::isfinite(mn2);  // mn2 is NaN or infinite if a component is
  if (!s_.initialised) {
    Initialise(acc, mag, use_mag);
    return;
  }
  if (!(dt > 0) || !std::isfinite(dt)) {
    ++s_.skipped;
    flags_ = kFlagSkipped;
    return;
  }
  if (!SameInterval(dt, s_.c_dt)) Coefficients(dt);
  ++s_.samples;
  // The recovery window runs down only while the heading is being corrected (or there is no
  // magnetometer): a disturbed field must not use it up.
  if (s_.recovery_time > 0 && (!use_mag || !s_.mag_disturbed))
    s_.recovery_time = std::max(0.0, s_.recovery_time - dt);
  flags_ = use_mag ? 0u : static_cast<uint32_t>(kFlag6D);

  // 0. Rest, every kTiltEvery samples (this sample ends a group when (block_n + 1) % kTiltEvery == 0).
  const bool group_end = (s_.block_n + 1) % kTiltEvery == 0;
  if (params_.rest_detection) {
    s_.rest_g4 += gyr;
    s_.rest_a4 += acc;
    if (group_end) {
      UpdateRest(s_.rest_g4, s_.rest_a4, s_.tilt_dt + dt);
      s_.rest_g4 = s_.rest_a4 = {};
    }
  }
  if (s_.rest) {
    // Rest ends at the sample whose gyro leaves it, not at its group's end: a hold that outlived
    // the motion's first samples would lose their rotation (125 deg/s for 3 samples: 3.8 deg).
    const Vec3 dg = gyr - s_.rest_gyr_lp;
    if (Dot(dg, dg) >= rest_th_gyr2_) EndRest();
  }
  if (s_.rest) flags_ |= kFlagRest;

  // 1. Strapdown (Eq. 1, exact exponential over dt) with the bias- and gain-corrected rate. At
  // confident rest the attitude is held: the rotation is zero, only noise would be integrated.
  // The rate error: the bias and the g-sensitivity's G f.
  const Vec3 err = params_.gsens_estimation ? s_.bias + s_.G * acc : s_.bias;
  const Vec3 u = gyr - err;
  const Vec3 w{s_.gain.x * u.x, s_.gain.y * u.y, s_.gain.z * u.z};
  const Vec3 dev = s_.rest && s_.rest_gyr_n > 0 ? (1.0 / s_.rest_gyr_n) * s_.rest_gyr_sum - err : s_.rest_gyr_lp - err;
  const bool hold = s_.rest && params_.rest_hold && Dot(dev, dev) < 0.01 * rest_th_gyr2_;
  if (!hold) {
    s_.q_IB = s_.q_IB * FromRotationVector(dt * w);
    if (s_.samples % kRenormEvery == 0) s_.q_IB = Normalized(s_.q_IB);
  }

  // 2. Specific force into I, summed over kTiltEvery samples: its low-pass (tau_acc, seconds) and
  // the tilt correction run on their mean, in TiltUpdate(). Every sample enters, impacts too: the low-pass
  // relies on the linear acceleration of a moving person averaging to zero, and a gate that drops
  // large samples biases it (BROAD trial 15: 29% of the samples are more than 6 m/s^2 off gravity).
  Vec3 a_I = Rotate(s_.q_IB, acc);
  if (has_lin_acc_)
    a_I = a_I - Rotate(Conj(s_.q_heading * s_.q_tilt), lin_acc_N_);  // f_N = a_N - g_N: keep -g_N
  s_.acc_time += dt;
  if (s_.acc_time < params_.tau_acc) flags_ |= kFlagInitialising;
  s_.tilt_a += a_I;
  s_.tilt_dt += dt;
  if (group_end) TiltUpdate();

  // 3. Heading, with the tilt of the last tilt update (its steps are ~1e-5 rad).
  if (use_mag) {
    UpdateMag(mag, gyr, dt);
    ++s_.block_mag_n;
    if (s_.samples % kRenormEvery == 0) s_.q_heading = Normalized(s_.q_heading);
  }

  // 4. Block sums for the slow update (adaptation, bias and gain). The block is short (kSlowEvery
  // samples), so the rotation and the rate are averaged separately and multiplied once per block.
  const Vec3 lin = a_I - s_.acc_lp2;
  s_.block_w2 += Dot(w, w);
  s_.block_a2 += Dot(lin, lin);
  s_.block_q = s_.block_q + s_.q_IB;
  s_.block_u += u;
  s_.block_gyr_last = w;
  s_.block_dt += dt;
  if (++s_.block_n >= kSlowEvery) SlowUpdate();
}

void AttitudeEstimator::TiltUpdate() {
  // The mean specific force in I of the last kTiltEvery samples through the low-pass, at that
  // rate: the filter's time constant (seconds) is 150x the interval (20 ms at 200 Hz), so the mean
  // loses nothing the filter passes.
  const double T = s_.tilt_dt;
  const Vec3 a_I = (1.0 / kTiltEvery) * s_.tilt_a;
  s_.tilt_dt = 0;
  s_.tilt_a = {};
  if (s_.acc_time < params_.tau_acc) {
    // Start: running mean of everything so far (fast initialisation); both stages hold it.
    Lp(s_.acc_lp1, a_I, T / s_.acc_time);
    s_.acc_lp2 = s_.acc_lp1;
  } else {
    // A second-order Butterworth with DC group delay tau (acc_butterworth, the default), or two
    // critically damped first-order stages of tau/2 each (the same delay, half the rejection above
    // the cut-off; with the adaptation it was session 10's filter).
    const double tau = s_.recovery_time > 0 ? std::min(s_.tau_eff, params_.saturation_tau_acc) : s_.tau_eff;
    if (params_.acc_butterworth) {
      if (tau != s_.bw_tau || !SameInterval(T, s_.bw_dt)) {  // coefficients cached for (tau, T)
        s_.bw = ButterworthLowPass(tau, T);
        if (s_.bw_tau == 0)  // first use: a filter that has seen the start's mean forever
          s_.acc_x1 = s_.acc_x2 = s_.acc_y2 = s_.acc_lp2;
        s_.bw_tau = tau;
        s_.bw_dt = T;
      }
      // acc_lp2 is the last output: the time constant may change between steps (a recovery)
      // without a jump.
      Butterworth2Step(s_.bw, a_I, s_.acc_x1, s_.acc_x2, s_.acc_lp2, s_.acc_y2);
    } else {
      const double k = T / (0.5 * tau + T);
      Lp(s_.acc_lp1, a_I, k);
      Lp(s_.acc_lp2, s_.acc_lp1, k);
    }
  }

  // Tilt: turn the filtered specific force onto NED up (0, 0, -1), fully, every step.
  // The shortest rotation taking v onto -z is proportional to (n - v_z, -v_y, v_x, 0), whose squared
  // norm is 2 n (n - v_z). Each step corrects fully, so v is within ~1e-5 rad of -z after the first
  // step; then (e2 = horizontal^2 / v_z^2 < 1e-6) a series in e2 replaces the square roots:
  // 1/n = (1 - e2/2 + 3 e2^2/8) / |v_z| and the half angle is s = (1 + e2/8) h / 2 with h the unit
  // horizontal part, exact to ~e2^3 (< 1e-18); cw = sqrt(1 - s^2) to the same order.
  const Vec3 v = Rotate(s_.q_tilt, s_.acc_lp2);
  const double hz2 = v.x * v.x + v.y * v.y;
  double cw, cx, cy;  // correction quaternion (cw, cx, cy, 0); cx, cy: half-angle vector
  if (v.z < 0 && hz2 < 1e-6 * v.z * v.z) {
    const double iz = -1.0 / v.z;
    const double e2 = hz2 * iz * iz;
    const double in = iz * (1.0 + e2 * (-0.5 + 0.375 * e2));
    const double g = 0.5 * in * (1.0 + 0.125 * e2);
    cx = -v.y * g;
    cy = v.x * g;
    const double s2 = cx * cx + cy * cy;
    cw = 1.0 - s2 * (0.5 + 0.125 * s2);
  } else {
    const double vn = std::sqrt(Dot(v, v));
    const double f = 1.0 / std::sqrt(std::max(2.0 * vn * (vn - v.z), 1e-300));
    cw = (vn - v.z) * f;
    cx = -v.y * f;
    cy = v.x * f;
  }
  {  // (cw, cx, cy, 0) * q_tilt, with the zero term dropped
    const Quat& t = s_.q_tilt;
    s_.q_tilt = {cw * t.w - cx * t.x - cy * t.y, cw * t.x + cx * t.w - cy * t.z,
                 cw * t.y + cx * t.z + cy * t.w, cw * t.z + cx * t.y - cy * t.x};
  }
  if (s_.block_n + 1 == AttitudeEstimator::kSlowEvery) s_.q_tilt = Normalized(s_.q_tilt);  // once a block
  s_.block_c[0] += 2.0 * cx;
  s_.block_c[1] += 2.0 * cy;
}

}  // namespace mocap::fusion
