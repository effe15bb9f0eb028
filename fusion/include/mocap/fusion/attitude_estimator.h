#pragma once
// mocap's attitude estimator: the product filter. Pure (no I/O, no clock, no LCM, no allocation).
//
// Structure. The body orientation is factored as
//     q_NB = q_heading * q_tilt * q_IB
// q_IB   strapdown integration of the bias-corrected gyro (Eq. 1 of the paper, exact exponential);
//        "I" is an almost-inertial frame that drifts only with the residual gyro bias.
// q_tilt tilt correction, a rotation about a horizontal axis. The specific force is rotated into I
//        and low-pass filtered there (a second-order Butterworth, DC delay tau_acc), where gravity
//        is (nearly) constant and a person's linear acceleration averages out; q_tilt keeps that
//        filtered vector vertical. This is the
//        linear-acceleration rejection: a translation does not tilt the estimate, and there is no
//        lag on rotations, which the gyro carries.
// q_heading rotation about the NED down axis that turns the horizontal magnetometer reading north,
//        applied with a first-order gain (time constant tau_mag), only while the field matches its
//        reference in magnitude and dip (magnetic disturbance rejection), slower while the field's
//        direction changes more than the rotation explains (mag_consistency: a field that is not
//        uniform); a new steady field is held to the direction it has, not turned to north.
// Gyro g-sensitivity (the rate error per specific force, 3x3): fitted to the rests' gyro means
// against their specific force; the bias filter works on the gyro less it.
// Gyro bias and scale: a 6-state Kalman filter (bias per axis, gain per axis). At rest (detected
// from gyro and accelerometer deviation) the gyro's mean since it became still measures the bias, and the
// attitude is held (zero-rate update: no angle random walk at rest). In motion the tilt corrections
// measure the error of the rate the gyro integration used, in the earth's horizontal plane; through
// the low-passed rotation (and rotation times rate) they observe bias and scale; while the field is
// trusted, the heading corrections observe the bias about the vertical. Low-cost MEMS gyros have
// scale errors of 0.2-3%; uncorrected, every fast turn tilts the estimate.
// Cost: the Kalman filter, the (optional) tilt time-constant adaptation and the magnetic
// disturbance test run every kSlowEvery samples on block sums.
//
// Fast initialisation: the first sample gives the attitude (TRIAD); the low-pass filters and the
// heading average the samples received so far until their time constants have passed, so the
// estimate is the best average, not a slow exponential start.
// 6D: pass a NaN magnetometer; the heading then changes only with the residual gyro bias.
// Variable dt: every step takes its own dt (seconds). state()/set_state(): save/restore bit-exactly.
// See fusion/README.md for the measured accuracy and every parameter.
#include <cstdint>

#include "mocap/common/quat.h"
#include "mocap/fusion/earth_frame.h"

namespace mocap::fusion {

struct AttitudeParams {
  /// Frame of Orientation(). Default NED.
  EarthFrame frame = EarthFrame::kNed;

  // --- Input plausibility --------------------------------------------------------------------
  /// A sample with a gyro component beyond this (deg/s) or an accelerometer component beyond
  /// max_acc (m/s^2) is rejected (kFlagOutOfRange | kFlagSkipped), never integrated. Defaults:
  /// mocap::limits (4000 deg/s, 400 m/s^2).
  double max_gyr = 4000.0;
  double max_acc = 400.0;

  // --- Inclination -------------------------------------------------------------------------
  /// Time constant of the low-pass of the specific force in the gyro frame, s. Larger rejects
  /// linear acceleration better but exposes gyro bias longer. Range [0.05, 60]. Default 3 s (VQF's).
  double tau_acc = 3.0;
  /// Adaptive tilt time constant: the effective time constant is
  ///   tau_acc * (1 + a_lin / acc_adapt_acc) / (1 + w / acc_adapt_gyr)
  /// with w the recent RMS rotation rate and a_lin the recent RMS linear acceleration (both
  /// smoothed over acc_adapt_tau). Fast rotation exposes the gyro's scale and alignment errors (trust
  /// the accelerometer more); strong linear acceleration corrupts the gravity direction (trust it less).
  /// deg/s, 0 disables the rotation term. Default 0 (off: fitted to BROAD, it lost to a fixed
  /// time constant on every class of the stress suite; 150 was session 10's).
  double acc_adapt_gyr = 0.0;
  /// m/s^2, 0 disables the acceleration term. Default 0 (off; 1 was session 10's).
  double acc_adapt_acc = 0.0;
  /// Smoothing time of w and a_lin, s. Range > 0. Default 7.5.
  double acc_adapt_tau = 7.5;
  /// The low-pass of the specific force: a second-order Butterworth (cut-off sqrt(2) / (2 pi tau),
  /// DC group delay tau; VQF's choice) when true, else two first-order stages of tau/2 (the same
  /// delay, half the rejection above the cut-off). Default true.
  bool acc_butterworth = true;

  // --- Heading -----------------------------------------------------------------------------
  /// Time constant of the magnetometer heading correction, s. Range [0.05, 600]. Default 16 s (long: it averages the orientation-dependent
  /// residual of the magnetometer calibration and the tilt error, amplified by tan(dip), out of the heading).
  double tau_mag = 16.0;

  // --- Gyro saturation -----------------------------------------------------------------------
  /// After MarkGyroSaturated() (the sample's gyro hit its range: the integrated rotation is wrong),
  /// for this long the tilt and heading converge fast and the bias/gain are not learnt, s. Default 3.
  double saturation_recovery_time = 3.0;
  /// Tilt time constant during the recovery, s. Default 0.3.
  double saturation_tau_acc = 0.3;
  /// Heading time constant during the recovery, s. Default 1.
  double saturation_tau_mag = 1.0;

  // --- Gyro bias and scale -------------------------------------------------------------------
  /// Estimate the gyro bias. Default true.
  bool bias_estimation = true;
  /// Estimate the gyro scale factor (gain) per axis from the tilt corrections during rotation.
  /// Default true.
  bool scale_estimation = true;
  /// Initial (and maximal) uncertainty of the gyro gain, 1 sigma, fraction (0.002 = 0.2%). Default 0.002:
  /// a tight prior, so only sustained evidence moves the gain.
  double scale_sigma_init = 0.002;
  /// Time for the gain uncertainty to grow back to scale_sigma_init, s. Default 2000.
  double scale_forgetting_time = 2000.0;
  /// The gain estimate is clipped to 1 +- this. Default 0.05.
  double scale_clip = 0.05;
  /// Estimate the gyro's g-sensitivity: a rate error G f proportional to the specific force f (a
  /// 3x3 matrix G; MEMS gyros' datasheets give ~0.1 deg/s per g), so a bias found at rest in one
  /// orientation is wrong in another by G (f - f_rest). Learnt from the rests alone: the gyro's
  /// mean at each rest against the specific force there (a least-squares fit of c + G f with c the
  /// bias, forgotten with bias_forgetting_time, and G with scale_forgetting_time). Default false
  /// (fusion/README: it breaks two stress-suite targets that are met without it).
  bool gsens_estimation = false;
  /// Prior uncertainty of each element of G, 1 sigma, deg/s per g. Default 0.1.
  double gsens_sigma_init = 0.1;
  /// Initial bias uncertainty (1 sigma), deg/s. Also the ceiling of the uncertainty. Default 0.5.
  double bias_sigma_init = 0.5;
  /// Time in which the bias uncertainty grows back from 0 to bias_sigma_init, s. Models bias
  /// drift (temperature). Range > 0. Default 600 s.
  double bias_forgetting_time = 600.0;
  /// Noise of the bias measurement from the tilt corrections in motion (1 sigma), deg/s. 0 disables
  /// bias estimation in motion. Default 0.3.
  double bias_sigma_motion = 0.3;
  /// Noise of the bias measurement from the heading corrections while the field is trusted
  /// (1 sigma), deg/s: it observes the bias about the earth vertical, which the accelerometer cannot.
  /// Weak by default: on real recordings the heading corrections also carry the magnetometer's
  /// orientation-dependent calibration residue (BROAD 9D total: 1.82 deg without it, 1.91 with 1.0,
  /// 2.05 with 0.3), but without it a wearer who never stands still keeps a vertical bias forever.
  /// 0 disables. Default 1.0.
  double bias_sigma_heading = 1.0;
  /// Noise of the bias measurement at rest (1 sigma), deg/s. Default 0.1.
  double bias_sigma_rest = 0.1;
  /// The bias estimate is clipped to +- this, deg/s. Default 2.0.
  double bias_clip = 2.0;

  // --- Rest detection ------------------------------------------------------------------------
  /// Rest detection on. Default true.
  bool rest_detection = true;
  /// Rest requires |gyro - its low-pass| below this, deg/s. Default 2.
  double rest_th_gyr = 2.0;
  /// Rest requires |acc - its low-pass| below this, m/s^2, the accelerometer read through a 2 Hz
  /// low-pass first (a vibrating mount that does not turn is at rest). Default 0.5.
  double rest_th_acc = 0.5;
  /// ... for at least this long, s. Default 0.7.
  double rest_min_time = 0.7;
  /// Time constant of the low-pass used by rest detection, s. Default 0.5.
  double rest_filter_tau = 0.5;
  /// At rest, hold the attitude (integrate no rotation) while the low-passed gyro is within
  /// rest_th_gyr / 10 of the bias estimate. Default true.
  bool rest_hold = true;

  // --- Magnetic disturbance rejection -------------------------------------------------------
  /// Reject the magnetometer while the field is off its reference. Default true.
  bool mag_rejection = true;
  /// Disturbed when ||B| - |B_ref|| > mag_norm_th * |B_ref|. Dimensionless. Default 0.1 (VQF's).
  double mag_norm_th = 0.1;
  /// ... or when the dip differs from the reference dip by more than this, deg. Default 7.
  double mag_dip_th = 7.0;
  /// The field must have been undisturbed this long before it is used again, s. Default 0.2.
  double mag_min_undisturbed_time = 0.2;
  /// Time constant of the reference field's slow adaptation while undisturbed, s. Default 30.
  double mag_ref_tau = 30.0;
  /// Time constant of the smoothing of the measured magnitude and dip, s. Default 0.01.
  double mag_current_tau = 0.01;
  /// A different field that stays constant this long while the sensor moves becomes the new
  /// reference (the wearer walked somewhere else), s. Default 20.
  double mag_new_time = 20.0;
  /// ... during the first seconds after start a shorter time is enough, s. Default 5.
  double mag_new_first_time = 5.0;
  /// ... "moves" means a gyro rate above this, deg/s. Default 20.
  double mag_new_min_gyr = 20.0;
  /// The field's consistency: a heading innovation that changes, per 1 s, by more than the
  /// corrections and the rotation explain (a field whose direction changes from place to place)
  /// slows the heading correction: tau_mag * (1 + (u / mag_consistency)^2) with u the RMS
  /// unexplained change, deg per second, over 10 s. 0 disables. Default 0.3 (0.5 before: the
  /// stress suite's gradient class 9D / 6D heading 1.17 -> 1.09, ferrous 0.95 -> 0.92, BROAD
  /// 1.794 -> 1.797 deg, its 9D heading with the offset removed 1.088 -> 1.042).
  double mag_consistency = 0.3;
  /// Reject samples whose heading disagrees with the gyro-propagated heading by more than this
  /// once converged, deg (a disturbance with the right magnitude and dip). 0 disables. Default 0.
  double mag_heading_th = 0.0;
  /// The start's heading average (a running mean of the heading errors, for up to tau_mag) ends
  /// at the sensor's first motion (a rate above mag_new_min_gyr) once it has averaged this long,
  /// s; from then the heading is corrected with tau_mag. A field that differs from place to place
  /// (indoors, near the floor) would otherwise pull the average as the wearer walks off: on the
  /// x-IMU3 recording the shank's heading moved 20-29 deg in the first steps. 0 = the average runs
  /// for tau_mag whatever happens. Default 1.
  double mag_start_time = 1.0;

  /// Throws std::invalid_argument naming the first invalid parameter.
  void Validate() const;
};

/// Everything the estimator remembers between samples. Plain data: copy it to save, assign it back
/// to restore; a restored estimator continues bit-for-bit like an uninterrupted one.
/// A second-order low-pass's coefficients (bilinear transform, so the numerator is b0 (1, 2, 1)):
/// y = b0 (x + 2 x1 + x2) - a1 y1 - a2 y2.
struct Butterworth2 {
  double b0, a1, a2;
};

struct AttitudeState {
  Quat q_IB;                 // gyro strapdown
  Quat q_tilt;               // I -> tilt-corrected frame T
  Quat q_heading;            // rotation about NED z, T -> N
  Vec3 acc_lp1, acc_lp2;     // two-stage low-pass of the specific force in I, m/s^2 (lp2: the output)
  Vec3 acc_x1, acc_x2, acc_y2;  // Butterworth state (direct form I: the last two inputs, the output before acc_lp2), m/s^2
  Butterworth2 bw;           // its coefficients, for bw_tau and bw_dt
  double bw_tau, bw_dt;
  double acc_time;           // time since start, s (for the averaging start)
  double tau_eff;            // current adapted tilt time constant, s
  double act_gyr2, act_acc2;  // smoothed |w|^2 (rad/s)^2 and |a_lin|^2 (m/s^2)^2
  // Kalman filter of x = [bias (rad/s) x3, gain x3]; P row major 6x6.
  Vec3 bias;
  Vec3 gain;
  double P[36];
  // The g-sensitivity's fit over the rests: per gyro axis j, the rest mean = gs_c[j] + G[j] . f,
  // every axis with the same regressor (1, f) and so one covariance gs_P (4x4, row major, rad/s
  // units and rad/s per m/s^2).
  Mat3 G;                    // rad/s per m/s^2 (zero until rests teach it)
  double gs_c[3];            // rad/s
  double gs_P[16];
  // Block accumulators between slow updates (sums over the block).
  int block_n;
  double block_dt;
  Quat block_q;                    // sum of q_IB
  Vec3 block_u;                    // sum of the bias-corrected gyro, rad/s
  double block_c[2];               // sum of the tilt correction angles (x, y), rad
  // The specific force's sum since the last tilt update (every kTiltEvery samples of the block).
  double tilt_dt;
  Vec3 tilt_a;                     // m/s^2
  double block_heading;            // sum of the heading corrections, rad
  int block_heading_n;             // samples with a heading correction in the block
  double block_w2;                 // sum |w|^2, (rad/s)^2
  double block_a2;                 // sum |a_lin|^2, (m/s^2)^2
  Vec3 block_gyr_last;             // corrected rate of the last sample, rad/s
  int block_mag_n;                 // magnetometer samples in the block
  Vec3 mag_last_T;                 // last field sample in the tilt frame
  double R_lp1[9], R_lp2[9], RU_lp1[9], RU_lp2[9];  // low-passed block means
  double R_x1[9], R_x2[9], R_y2[9], RU_x1[9], RU_x2[9], RU_y2[9];  // their Butterworth state (lp2 = output)
  bool R_bw_started;
  Butterworth2 bwb;          // their coefficients, for bwb_tau and the block's interval bwb_dt
  double bwb_tau, bwb_dt;
  // rest detection
  Vec3 rest_gyr_lp, rest_acc_lp;
  Vec3 ra_x1, ra_x2, ra_y1, ra_y2;  // the rest test's accelerometer pre-filter (Butterworth) state
  Vec3 rest_gyr_sum;         // sum of the gyro since the still condition began (the bias at rest)
  Vec3 rest_acc_sum;         // ... and of the specific force
  Vec3 rest_g4, rest_a4;     // gyro and specific force summed over the current tilt group
  double rest_gyr_n;
  double recovery_time;      // s of fast convergence left after a gyro saturation
  double rest_time;          // s spent below the rest thresholds
  bool rest;
  // magnetometer
  double mag_norm_ref, mag_dip_cos_ref, mag_dip_sin_ref;  // reference |B| and dip (unit (h, z))
  double mag_norm_cur, mag_h_cur, mag_z_cur;               // smoothed |B| and unit (horizontal, down)
  double mag_norm_cand, mag_h_cand, mag_z_cand;            // candidate new reference
  double mag_cand_time;      // s the candidate has been stable while moving
  // The horizontal direction (cos, sin) in N that the reference field is held to: north (1, 0) for
  // the first reference; a new field accepted once the heading has converged keeps the heading it
  // had (its direction then), and the first reference is kept as home to return to.
  double mag_ref_c, mag_ref_s;
  double mag_cand_dx, mag_cand_dy;  // the candidate field's mean horizontal direction in N while it stood
  double mag_e_lp, mag_e2_lp;  // the heading innovation's mean and variance about it, rad, rad^2
  // The field's consistency over 1 s windows: the innovation's change that neither the corrections
  // nor the rotation explain (a field that turns from place to place).
  double cons_sum, cons_sum2, cons_n, cons_corr, cons_rot, cons_time, cons_prev_mean, cons_u2;
  double cons_k_factor;      // 1 / (1 + cons_u2 / mag_consistency^2): the heading gain's factor (once per window)
  bool cons_prev_valid;
  double mag_home_norm, mag_home_h, mag_home_z;
  bool mag_on_home;
  double mag_undisturbed_time;
  double mag_time;           // s of valid magnetometer data seen
  double mag_heading_gain_n; // samples used so far for the heading average at start
  double mag_start_n;        // samples of that average during the tilt start phase
  double mag_start_time;     // s of that average
  bool mag_ref_valid;
  bool mag_disturbed;
  bool initialised;
  int64_t samples;
  int64_t skipped;
  // coefficients cached for the last dt (recomputed when dt changes)
  double c_dt, c_k_rest, c_k_mag, c_k_row;
  Butterworth2 c_rest_bw;    // the rest test's accelerometer pre-filter
};

/// Status bits of the last update (segment_orientation_t.FLAG_* use the same values).
enum AttitudeFlags : uint32_t {
  kFlagRest = 1,
  kFlagMagDisturbed = 2,
  kFlag6D = 8,
  kFlagInitialising = 16,
  kFlagSkipped = 64,
  kFlagOutOfRange = 128,  // the skipped sample was beyond max_gyr / max_acc
};

class AttitudeEstimator {
 public:
  /// Throws std::invalid_argument naming the parameter if one is out of range.
  explicit AttitudeEstimator(const AttitudeParams& params = {});

  /// One sample: gyr rad/s, acc m/s^2 (specific force), mag any consistent unit (NaN = none, 6D),
  /// all in the body (sensor) frame; dt s since the previous sample (ignored on the first).
  /// Non-finite gyro/acc, a zero accelerometer or dt <= 0 skip the sample (flags() has kFlagSkipped);
  /// a gyro or accelerometer beyond max_gyr / max_acc too (and kFlagOutOfRange). A magnetometer
  /// that is not finite (or overflows) is ignored for that sample (6D).
  void Update(Vec3 gyr, Vec3 acc, Vec3 mag, double dt);

  /// q_FB: body-to-earth orientation in params().frame.
  Quat Orientation() const { return NedToFrame(OrientationNed(), params_.frame); }
  Quat OrientationNed() const { return s_.q_heading * s_.q_tilt * s_.q_IB; }
  /// Number of samples between Kalman (bias/scale) and adaptation updates.
  static constexpr int kSlowEvery = 16;
  /// Gyro bias estimate, rad/s, body frame, and its 1-sigma uncertainty (sqrt of the trace of its
  /// covariance), rad/s.
  Vec3 bias() const { return s_.bias; }
  /// Gyro gain estimate per axis (true rate = gain * (measured - bias)).
  Vec3 gain() const { return s_.gain; }
  double bias_sigma() const;
  uint32_t flags() const { return flags_; }
  bool rest() const { return s_.rest; }
  bool mag_disturbed() const { return s_.mag_disturbed; }

  const AttitudeState& state() const { return s_; }
  void set_state(const AttitudeState& s) { s_ = s; }
  /// Back to the state before the first sample (params kept).
  void Reset();
  /// The gyro of the last sample was saturated (from the sensor's flags): recover fast.
  void MarkGyroSaturated() { s_.recovery_time = params_.saturation_recovery_time; }
  bool recovering() const { return s_.recovery_time > 0; }
  /// Sets the bias estimate and its uncertainty (1 sigma, rad/s), e.g. from calibration.
  void SetBias(Vec3 bias, double sigma);
  /// Velocity aiding: the sensor's known linear acceleration, NED, m/s^2 (gravity not included),
  /// e.g. the wearer's from its GNSS velocity. Subtracted from the specific force before the tilt
  /// low-pass, so a sustained acceleration (speeding up, running a curve: v^2/r) does not tilt
  /// the estimate. Held until changed; zero (the default) leaves the filter exactly as without.
  /// An input, not part of state().
  void SetLinearAcceleration(Vec3 a_N) {
    lin_acc_N_ = a_N;
    has_lin_acc_ = a_N.x != 0 || a_N.y != 0 || a_N.z != 0;
  }
  const AttitudeParams& params() const { return params_; }

 private:
  void Initialise(Vec3 acc, Vec3 mag, bool use_mag);
  void Coefficients(double dt);
  void UpdateRest(Vec3 gyr_sum, Vec3 acc_sum, double T);
  void UpdateMag(Vec3 mag, Vec3 gyr, double dt);
  void MagDisturbance(Vec3 gyr, double dt);
  void TiltUpdate();
  void SlowUpdate();
  void GsensUpdate(Vec3 gyr_mean, Vec3 f_mean, double T);
  void EndRest();

  AttitudeParams params_;
  AttitudeState s_{};
  uint32_t flags_ = 0;
  Vec3 lin_acc_N_{0, 0, 0};
  bool has_lin_acc_ = false;
  // Derived once from params_ (units converted).
  double bias_var_init_, bias_var_motion_, bias_var_heading_, bias_var_rest_, bias_clip_, scale_var_init_;
  double gsens_var_init_, gsens_clip_;
  double acc_adapt_gyr_, acc_adapt_acc_, max_gyr_;
  double rest_th_gyr2_, rest_th_acc2_, mag_cos_dip_th_, mag_new_min_gyr2_, mag_heading_th_, mag_consistency_;
};

}  // namespace mocap::fusion
