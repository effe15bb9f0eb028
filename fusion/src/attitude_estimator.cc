#include "mocap/fusion/attitude_estimator.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "mocap/fusion/gauss_newton_filter.h"  // InitialOrientation

namespace mocap::fusion {
namespace {

constexpr double kDeg = M_PI / 180.0;

void Require(bool ok, const char* name, const char* what, double value) {
  if (!ok)
    throw std::invalid_argument(std::string("attitude.") + name + " must be " + what + ", got " +
                                std::to_string(value));
}

// First-order low-pass step with coefficient k in (0, 1].
inline void Lp(double& y, double x, double k) { y += k * (x - y); }
inline void Lp(Vec3& y, Vec3 x, double k) { y += k * (x - y); }

// Inverse of a symmetric positive definite 3x3 matrix (row major).
void Inverse3(const double a[9], double inv[9]) {
  const double c00 = a[4] * a[8] - a[5] * a[7];
  const double c01 = a[5] * a[6] - a[3] * a[8];
  const double c02 = a[3] * a[7] - a[4] * a[6];
  const double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
  const double id = 1.0 / det;
  inv[0] = c00 * id;
  inv[1] = (a[2] * a[7] - a[1] * a[8]) * id;
  inv[2] = (a[1] * a[5] - a[2] * a[4]) * id;
  inv[3] = c01 * id;
  inv[4] = (a[0] * a[8] - a[2] * a[6]) * id;
  inv[5] = (a[2] * a[3] - a[0] * a[5]) * id;
  inv[6] = c02 * id;
  inv[7] = (a[1] * a[6] - a[0] * a[7]) * id;
  inv[8] = (a[0] * a[4] - a[1] * a[3]) * id;
}

// Rotation about the NED z axis by a small or large angle a (rad).
inline Quat RotZ(double a) {
  const double h = 0.5 * a;
  if (std::fabs(h) < 1e-3) {
    const double h2 = h * h;
    return {1.0 - h2 / 2.0, 0, 0, h * (1.0 - h2 / 6.0)};
  }
  return {std::cos(h), 0, 0, std::sin(h)};
}

inline void RowMajor(const Quat& q, double R[9]) {
  const Mat3 M = ToRotationMatrix(q);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R[3 * r + c] = M.m[r][c];
}

}  // namespace

void AttitudeParams::Validate() const {
  Require(tau_acc >= 0.05 && tau_acc <= 60, "tau_acc", "in [0.05, 60] s", tau_acc);
  Require(acc_adapt_gyr >= 0, "acc_adapt_gyr", ">= 0 deg/s", acc_adapt_gyr);
  Require(acc_adapt_acc >= 0, "acc_adapt_acc", ">= 0 m/s^2", acc_adapt_acc);
  Require(acc_adapt_tau > 0, "acc_adapt_tau", "> 0 s", acc_adapt_tau);
  Require(tau_mag >= 0.05 && tau_mag <= 600, "tau_mag", "in [0.05, 600] s", tau_mag);
  Require(bias_sigma_init > 0, "bias_sigma_init", "> 0 deg/s", bias_sigma_init);
  Require(bias_forgetting_time > 0, "bias_forgetting_time", "> 0 s", bias_forgetting_time);
  Require(bias_sigma_motion >= 0, "bias_sigma_motion", ">= 0 deg/s", bias_sigma_motion);
  Require(bias_sigma_heading >= 0, "bias_sigma_heading", ">= 0 deg/s", bias_sigma_heading);
  Require(bias_sigma_rest > 0, "bias_sigma_rest", "> 0 deg/s", bias_sigma_rest);
  Require(bias_clip > 0, "bias_clip", "> 0 deg/s", bias_clip);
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
}

AttitudeEstimator::AttitudeEstimator(const AttitudeParams& params) : params_(params) {
  params_.Validate();
  const double d2 = kDeg * kDeg;
  bias_var_init_ = params_.bias_sigma_init * params_.bias_sigma_init * d2;
  bias_var_motion_ = params_.bias_sigma_motion * params_.bias_sigma_motion * d2;
  bias_var_heading_ = params_.bias_sigma_heading * params_.bias_sigma_heading * d2;
  bias_var_rest_ = params_.bias_sigma_rest * params_.bias_sigma_rest * d2;
  bias_clip_ = params_.bias_clip * kDeg;
  acc_adapt_gyr_ = params_.acc_adapt_gyr * kDeg;
  acc_adapt_acc_ = params_.acc_adapt_acc;
  rest_th_gyr2_ = params_.rest_th_gyr * params_.rest_th_gyr * d2;
  rest_th_acc2_ = params_.rest_th_acc * params_.rest_th_acc;
  mag_cos_dip_th_ = std::cos(params_.mag_dip_th * kDeg);
  mag_new_min_gyr2_ = params_.mag_new_min_gyr * params_.mag_new_min_gyr * d2;
  mag_heading_th_ = params_.mag_heading_th * kDeg;
  Reset();
}

void AttitudeEstimator::Reset() {
  s_ = AttitudeState{};
  for (int i = 0; i < 9; ++i) s_.P[i] = (i % 4 == 0) ? bias_var_init_ : 0.0;
  flags_ = kFlagInitialising;
}

void AttitudeEstimator::SetBias(Vec3 bias, double sigma) {
  s_.bias = bias;
  for (int i = 0; i < 9; ++i) s_.P[i] = (i % 4 == 0) ? sigma * sigma : 0.0;
}

double AttitudeEstimator::bias_sigma() const { return std::sqrt(s_.P[0] + s_.P[4] + s_.P[8]); }

void AttitudeEstimator::Initialise(Vec3 acc, Vec3 mag, bool use_mag) {
  // TRIAD from the first sample; the tilt low-pass starts from this sample in I.
  s_.q_IB = InitialOrientation(acc, use_mag ? mag : Vec3{NAN, NAN, NAN});
  s_.q_tilt = Quat::Identity();
  s_.q_heading = Quat::Identity();
  double x[12];
  const Vec3 a_I = Rotate(s_.q_IB, acc);
  x[0] = a_I.x, x[1] = a_I.y, x[2] = a_I.z;
  RowMajor(s_.q_IB, x + 3);
  for (int i = 0; i < 12; ++i) s_.lp_1[i] = s_.lp_2[i] = x[i];
  s_.acc_lp = a_I;
  std::copy(x + 3, x + 12, s_.R_lp);
  s_.rest_gyr_lp = {};
  s_.rest_acc_lp = acc;
  s_.initialised = true;
  flags_ = kFlagInitialising | (use_mag ? 0u : static_cast<uint32_t>(kFlag6D));
}

void AttitudeEstimator::UpdateRest(Vec3 gyr, Vec3 acc, double dt) {
  const double k = dt / (params_.rest_filter_tau + dt);
  Lp(s_.rest_gyr_lp, gyr, k);
  Lp(s_.rest_acc_lp, acc, k);
  const Vec3 dg = gyr - s_.rest_gyr_lp;
  const Vec3 da = acc - s_.rest_acc_lp;
  // Also |low-passed gyro| within the bias range: a steady rotation about the vertical keeps both
  // deviations small but is not rest.
  const bool still = Dot(dg, dg) < rest_th_gyr2_ && Dot(da, da) < rest_th_acc2_ &&
                     Dot(s_.rest_gyr_lp, s_.rest_gyr_lp) < bias_clip_ * bias_clip_;
  s_.rest_time = still ? s_.rest_time + dt : 0.0;
  s_.rest = still && s_.rest_time >= params_.rest_min_time;
}

// Kalman update of the bias with a 2-row measurement z = H (b_true - b) + v, var(v) = r.
void AttitudeEstimator::BiasUpdate2(const double h0[3], const double h1[3], double z0, double z1,
                                    double r) {
  double* P = s_.P;
  double PH0[3], PH1[3];  // P H^T columns
  for (int i = 0; i < 3; ++i) {
    PH0[i] = P[3 * i] * h0[0] + P[3 * i + 1] * h0[1] + P[3 * i + 2] * h0[2];
    PH1[i] = P[3 * i] * h1[0] + P[3 * i + 1] * h1[1] + P[3 * i + 2] * h1[2];
  }
  const double s00 = h0[0] * PH0[0] + h0[1] * PH0[1] + h0[2] * PH0[2] + r;
  const double s01 = h0[0] * PH1[0] + h0[1] * PH1[1] + h0[2] * PH1[2];
  const double s11 = h1[0] * PH1[0] + h1[1] * PH1[1] + h1[2] * PH1[2] + r;
  const double id = 1.0 / (s00 * s11 - s01 * s01);
  const double i00 = s11 * id, i01 = -s01 * id, i11 = s00 * id;
  double K0[3], K1[3];
  for (int i = 0; i < 3; ++i) {
    K0[i] = PH0[i] * i00 + PH1[i] * i01;
    K1[i] = PH0[i] * i01 + PH1[i] * i11;
  }
  s_.bias.x += K0[0] * z0 + K1[0] * z1;
  s_.bias.y += K0[1] * z0 + K1[1] * z1;
  s_.bias.z += K0[2] * z0 + K1[2] * z1;
  // P -= K (H P) = K0 PH0^T + K1 PH1^T (P symmetric).
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) P[3 * i + j] -= K0[i] * PH0[j] + K1[i] * PH1[j];
}

void AttitudeEstimator::BiasUpdate1(const double h[3], double z, double r) {
  double* P = s_.P;
  double PH[3];
  for (int i = 0; i < 3; ++i) PH[i] = P[3 * i] * h[0] + P[3 * i + 1] * h[1] + P[3 * i + 2] * h[2];
  const double s = h[0] * PH[0] + h[1] * PH[1] + h[2] * PH[2] + r;
  const double is = 1.0 / s;
  s_.bias.x += PH[0] * is * z;
  s_.bias.y += PH[1] * is * z;
  s_.bias.z += PH[2] * is * z;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) P[3 * i + j] -= PH[i] * PH[j] * is;
}

void AttitudeEstimator::UpdateBiasRest(double dt) {
  // z = low-passed gyro, H = I: K = P (P + r I)^-1.
  double* P = s_.P;
  const double r = bias_var_rest_ / dt;
  double S[9], Si[9], K[9];
  for (int i = 0; i < 9; ++i) S[i] = P[i] + ((i % 4 == 0) ? r : 0.0);
  Inverse3(S, Si);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      K[3 * i + j] = P[3 * i] * Si[j] + P[3 * i + 1] * Si[3 + j] + P[3 * i + 2] * Si[6 + j];
  const Vec3 e = s_.rest_gyr_lp - s_.bias;
  s_.bias.x += K[0] * e.x + K[1] * e.y + K[2] * e.z;
  s_.bias.y += K[3] * e.x + K[4] * e.y + K[5] * e.z;
  s_.bias.z += K[6] * e.x + K[7] * e.y + K[8] * e.z;
  double KP[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      KP[3 * i + j] = K[3 * i] * P[j] + K[3 * i + 1] * P[3 + j] + K[3 * i + 2] * P[6 + j];
  for (int i = 0; i < 9; ++i) P[i] -= KP[i];
}

void AttitudeEstimator::UpdateMag(Vec3 mag, Vec3 gyr, double dt, double* heading_rate) {
  *heading_rate = 0.0;
  const Quat q_TB = s_.q_tilt * s_.q_IB;
  const Vec3 m_T = Rotate(q_TB, mag);  // tilt-corrected, before the heading correction
  const double hx = m_T.x, hy = m_T.y;
  const double n = Norm(m_T);
  const double h = std::sqrt(hx * hx + hy * hy);
  const double hu = h / n, zu = m_T.z / n;  // unit (horizontal, down) components

  s_.mag_time += dt;
  if (!s_.mag_ref_valid) {
    s_.mag_norm_ref = s_.mag_norm_cur = s_.mag_norm_cand = n;
    s_.mag_dip_cos_ref = s_.mag_h_cur = s_.mag_h_cand = hu;
    s_.mag_dip_sin_ref = s_.mag_z_cur = s_.mag_z_cand = zu;
    s_.mag_ref_valid = true;
  } else {
    const double k = dt / (params_.mag_current_tau + dt);
    Lp(s_.mag_norm_cur, n, k);
    Lp(s_.mag_h_cur, hu, k);
    Lp(s_.mag_z_cur, zu, k);
  }

  // Heading error of this sample in NED: the horizontal field should point north (+x).
  const Quat& qh = s_.q_heading;  // (c, 0, 0, s): cos(d) = c^2 - s^2, sin(d) = 2cs
  const double cd = qh.w * qh.w - qh.z * qh.z, sd = 2.0 * qh.w * qh.z;
  const double nx = cd * hx - sd * hy, ny = sd * hx + cd * hy;
  const double err = std::atan2(ny, nx);

  bool disturbed = false;
  if (params_.mag_rejection) {
    auto off = [&](double norm_a, double h_a, double z_a, double norm_b, double h_b, double z_b) {
      const double c = (h_a * h_b + z_a * z_b) / std::sqrt((h_a * h_a + z_a * z_a) * (h_b * h_b + z_b * z_b));
      return std::fabs(norm_a - norm_b) > params_.mag_norm_th * norm_b || c < mag_cos_dip_th_;
    };
    disturbed = off(s_.mag_norm_cur, s_.mag_h_cur, s_.mag_z_cur, s_.mag_norm_ref, s_.mag_dip_cos_ref,
                    s_.mag_dip_sin_ref);
    const bool converged = s_.mag_heading_gain_n * dt > params_.tau_mag;
    if (!disturbed && mag_heading_th_ > 0 && converged && std::fabs(err) > mag_heading_th_)
      disturbed = true;
    if (disturbed) {
      // A new, steady field while moving becomes the reference after mag_new_time.
      if (off(s_.mag_norm_cur, s_.mag_h_cur, s_.mag_z_cur, s_.mag_norm_cand, s_.mag_h_cand,
              s_.mag_z_cand)) {
        s_.mag_norm_cand = s_.mag_norm_cur;
        s_.mag_h_cand = s_.mag_h_cur;
        s_.mag_z_cand = s_.mag_z_cur;
        s_.mag_cand_time = 0.0;
      } else {
        const double k = dt / (params_.mag_ref_tau + dt);
        Lp(s_.mag_norm_cand, s_.mag_norm_cur, k);
        Lp(s_.mag_h_cand, s_.mag_h_cur, k);
        Lp(s_.mag_z_cand, s_.mag_z_cur, k);
        if (Dot(gyr, gyr) > mag_new_min_gyr2_) s_.mag_cand_time += dt;
        const double need = converged ? params_.mag_new_time : params_.mag_new_first_time;
        if (s_.mag_cand_time >= need) {
          s_.mag_norm_ref = s_.mag_norm_cand;
          s_.mag_dip_cos_ref = s_.mag_h_cand;
          s_.mag_dip_sin_ref = s_.mag_z_cand;
          s_.mag_cand_time = 0.0;
          s_.mag_undisturbed_time = params_.mag_min_undisturbed_time;
          disturbed = false;
        }
      }
    }
  }
  s_.mag_disturbed = disturbed;
  if (disturbed) {
    s_.mag_undisturbed_time = 0.0;
    flags_ |= kFlagMagDisturbed;
    return;
  }
  s_.mag_undisturbed_time += dt;
  if (s_.mag_undisturbed_time < params_.mag_min_undisturbed_time && s_.mag_time > params_.mag_min_undisturbed_time)
    return;

  if (params_.mag_rejection) {
    // The reference follows slow, undisturbed changes (running mean at start).
    const double k = dt / std::max(params_.mag_ref_tau + dt, s_.mag_time);
    Lp(s_.mag_norm_ref, s_.mag_norm_cur, k);
    Lp(s_.mag_dip_cos_ref, s_.mag_h_cur, k);
    Lp(s_.mag_dip_sin_ref, s_.mag_z_cur, k);
    s_.mag_norm_cand = s_.mag_norm_cur;
    s_.mag_h_cand = s_.mag_h_cur;
    s_.mag_z_cand = s_.mag_z_cur;
    s_.mag_cand_time = 0.0;
  }

  // First-order heading correction; at start the running mean of the heading errors.
  s_.mag_heading_gain_n += 1.0;
  const double k = std::max(dt / (params_.tau_mag + dt), 1.0 / s_.mag_heading_gain_n);
  const double corr = -k * err;
  s_.q_heading = Normalized(RotZ(corr) * s_.q_heading);
  if (s_.mag_heading_gain_n * dt > params_.tau_mag) *heading_rate = corr / dt;
}

void AttitudeEstimator::Update(Vec3 gyr, Vec3 acc, Vec3 mag, double dt) {
  const double an2 = Dot(acc, acc);
  if (!IsFinite(gyr) || !IsFinite(acc) || !(an2 > 0)) {
    ++s_.skipped;
    flags_ = kFlagSkipped;
    return;
  }
  const bool use_mag = IsFinite(mag) && Dot(mag, mag) > 0;
  if (!s_.initialised) {
    Initialise(acc, mag, use_mag);
    return;
  }
  if (!(dt > 0) || !std::isfinite(dt)) {
    ++s_.skipped;
    flags_ = kFlagSkipped;
    return;
  }
  ++s_.samples;
  flags_ = use_mag ? 0u : static_cast<uint32_t>(kFlag6D);

  if (params_.rest_detection) UpdateRest(gyr, acc, dt);
  if (s_.rest) flags_ |= kFlagRest;

  // 1. Strapdown (Eq. 1, exact exponential over dt).
  s_.q_IB = Normalized(s_.q_IB * FromRotationVector(dt * (gyr - s_.bias)));

  // 2. Specific force into I. Every sample enters, impacts too: the low-pass relies on the linear
  // acceleration of a moving person averaging to zero, and a gate that drops large samples biases it
  // (BROAD trial 15: 29% of the samples are more than 6 m/s^2 off gravity).
  const Vec3 a_I = Rotate(s_.q_IB, acc);
  s_.acc_time += dt;
  double x[12];
  x[0] = a_I.x, x[1] = a_I.y, x[2] = a_I.z;
  RowMajor(s_.q_IB, x + 3);
  if (s_.acc_time < params_.tau_acc) {
    // Start: running mean of everything so far (fast initialisation); both stages hold the mean.
    const double k = dt / s_.acc_time;
    for (int i = 0; i < 12; ++i) {
      s_.lp_1[i] += k * (x[i] - s_.lp_1[i]);
      s_.lp_2[i] = s_.lp_1[i];
    }
    flags_ |= kFlagInitialising;
  } else {
    const double ka = dt / (params_.acc_adapt_tau + dt);
    const Vec3 w = gyr - s_.bias, lin = a_I - s_.acc_lp;
    Lp(s_.act_gyr2, Dot(w, w), ka);
    Lp(s_.act_acc2, Dot(lin, lin), ka);
    double tau = params_.tau_acc;
    if (acc_adapt_acc_ > 0) tau *= 1.0 + std::sqrt(s_.act_acc2) / acc_adapt_acc_;
    if (acc_adapt_gyr_ > 0) tau /= 1.0 + std::sqrt(s_.act_gyr2) / acc_adapt_gyr_;
    // Two critically damped first-order stages of tau/2 each: DC group delay tau. (A Butterworth
    // pair with the same delay rejects more at 1 Hz but tracks the drift worse: BROAD inclination
    // 0.85 deg against 0.78 deg.)
    const double k = dt / (0.5 * tau + dt);
    for (int i = 0; i < 12; ++i) {
      s_.lp_1[i] += k * (x[i] - s_.lp_1[i]);
      s_.lp_2[i] += k * (s_.lp_1[i] - s_.lp_2[i]);
    }
  }
  s_.acc_lp = {s_.lp_2[0], s_.lp_2[1], s_.lp_2[2]};
  std::copy(s_.lp_2 + 3, s_.lp_2 + 12, s_.R_lp);

  // 3. Tilt: turn the filtered specific force onto NED up (0, 0, -1), fully, every step.
  const Vec3 v = Normalized(Rotate(s_.q_tilt, s_.acc_lp));
  const double w = std::sqrt(std::max(0.5 * (1.0 - v.z), 1e-12));
  const double cx = -v.y / (2.0 * w), cy = v.x / (2.0 * w);  // half-angle vector of the correction
  s_.q_tilt = Normalized(Quat{w, cx, cy, 0.0} * s_.q_tilt);

  // 4. Heading.
  double heading_rate = 0.0;
  if (use_mag) UpdateMag(mag, gyr, dt, &heading_rate);

  // 5. Gyro bias.
  if (params_.bias_estimation) {
    const double grow = bias_var_init_ / params_.bias_forgetting_time * dt;
    for (int i = 0; i < 9; i += 4) s_.P[i] = std::min(s_.P[i] + grow, bias_var_init_);
    if (s_.rest) {
      UpdateBiasRest(dt);
    } else {
      const bool started = !(flags_ & kFlagInitialising);
      if (bias_var_motion_ > 0 && started) {
        // The correction rate -c/dt measures the horizontal bias error in the tilt frame through
        // the low-passed R_TB (the correction lags the drift by the same low-pass).
        double Rt[9], H[9];
        RowMajor(s_.q_tilt, Rt);
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            H[3 * i + j] = Rt[3 * i] * s_.R_lp[j] + Rt[3 * i + 1] * s_.R_lp[3 + j] +
                           Rt[3 * i + 2] * s_.R_lp[6 + j];
        const double z0 = -2.0 * cx / dt, z1 = -2.0 * cy / dt;
        BiasUpdate2(H, H + 3, z0, z1, bias_var_motion_ / dt);
      }
      if (bias_var_heading_ > 0 && heading_rate != 0.0) {
        // Heading corrections measure the bias about the earth vertical: row 2 of R_NB.
        const Quat q_NB = OrientationNed();
        const double h[3] = {2 * (q_NB.x * q_NB.z - q_NB.w * q_NB.y), 2 * (q_NB.y * q_NB.z + q_NB.w * q_NB.x),
                             1 - 2 * (q_NB.x * q_NB.x + q_NB.y * q_NB.y)};
        BiasUpdate1(h, -heading_rate, bias_var_heading_ / dt);
      }
    }
    s_.bias.x = std::clamp(s_.bias.x, -bias_clip_, bias_clip_);
    s_.bias.y = std::clamp(s_.bias.y, -bias_clip_, bias_clip_);
    s_.bias.z = std::clamp(s_.bias.z, -bias_clip_, bias_clip_);
  }
}

}  // namespace mocap::fusion
