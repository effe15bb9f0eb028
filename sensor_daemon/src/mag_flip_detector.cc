#include "mocap/sensor/mag_flip_detector.h"

#include <cmath>

namespace mocap::sensor {

MagFlipDetector::MagFlipDetector(double dip_ref_deg, double tau, double learn_time, double persist)
    : tau_(tau), learn_time_(learn_time), persist_(persist) {
  if (std::isfinite(dip_ref_deg)) {
    ref_ = std::sin(dip_ref_deg * M_PI / 180.0);
    have_ref_ = true;
  }
}

void MagFlipDetector::Reset() {
  started_ = false;
  flipped_ = false;
  evidence_t_ = 0;
}

bool MagFlipDetector::Update(Vec3 a, Vec3 m, double dt) {
  const double na = Norm(a), nm = Norm(m);
  if (!(na > 0) || !(nm > 0) || !IsFinite(a) || !IsFinite(m)) return flipped_;
  // Quasi-static samples only. Gravity magnitude: 9.80665 unless the calibration scale differs; a
  // slow running mean of |a| keeps the test unit-free.
  g_ = g_ == 0 ? na : g_ + 0.001 * (na - g_);
  if (std::fabs(na - g_) > 0.1 * g_) return flipped_;
  const double s = -Dot(a, m) / (na * nm);
  if (!started_) {
    lp_ = s;
    started_ = true;
  } else {
    lp_ += dt / (tau_ + dt) * (s - lp_);
  }
  if (!have_ref_) {
    learn_sum_ += s * dt;
    learned_t_ += dt;
    if (learned_t_ >= learn_time_) {
      ref_ = learn_sum_ / learned_t_;
      have_ref_ = true;
    }
    return flipped_;
  }
  // Only meaningful where the field dips: |sin(dip)| > 0.2 (dip beyond ~12 deg).
  if (std::fabs(ref_) <= 0.2) return flipped_;
  const double x = lp_ * (ref_ > 0 ? 1.0 : -1.0), r = std::fabs(ref_);
  if (!flipped_) {
    evidence_t_ = x < -0.5 * r ? evidence_t_ + dt : 0.0;
    if (evidence_t_ >= persist_) flipped_ = true;
  } else if (x > 0.5 * r) {
    flipped_ = false;
    evidence_t_ = 0;
  }
  return flipped_;
}

}  // namespace mocap::sensor
