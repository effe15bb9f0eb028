#include "mocap/sensor/device_clock.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mocap::sensor {

// ---------------------------------------------------------------------------------------------
// DeviceClock

void DeviceClock::Reset() {
  bins_.clear();
  have_ = false;
  off_ = drift_ = 0;
  disagree_ = 0;
}

void DeviceClock::Fit() {
  // Least squares of the bins' minima: diff = off + drift * (device - ref).
  ref_device_ = bins_.back().device;
  if (bins_.size() < 2) {
    off_ = static_cast<double>(bins_.back().diff);
    drift_ = 0;
    have_ = true;
    return;
  }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(bins_.size());
  for (const Bin& b : bins_) {
    const double x = 1e-6 * static_cast<double>(b.device - ref_device_);  // s
    const double y = static_cast<double>(b.diff - bins_.back().diff);     // us
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double den = n * sxx - sx * sx;
  double slope = den > 1e-12 ? (n * sxy - sx * sy) / den : 0;  // us per s = ppm
  const double max = p_.max_drift_ppm;
  slope = std::clamp(slope, -max, max);
  // The line through the lower envelope: no bin's minimum lies below it.
  double lift = std::numeric_limits<double>::infinity();
  for (const Bin& b : bins_) {
    const double x = 1e-6 * static_cast<double>(b.device - ref_device_);
    lift = std::min(lift, static_cast<double>(b.diff - bins_.back().diff) - slope * x);
  }
  off_ = static_cast<double>(bins_.back().diff) + lift;
  drift_ = slope * 1e-6;
  have_ = true;
}

int64_t DeviceClock::ToHost(int64_t device_us) const {
  if (!have_) return 0;
  return device_us + static_cast<int64_t>(std::llround(off_ + drift_ * static_cast<double>(device_us - ref_device_)));
}

double DeviceClock::offset_us() const { return have_ ? off_ : NAN; }

int64_t DeviceClock::Update(int64_t device_us, int64_t host_us) {
  ++samples_;
  const int64_t diff = host_us - device_us;
  if (have_) {
    const bool back = device_us < last_device_;
    const double err = static_cast<double>(diff) - (off_ + drift_ * static_cast<double>(device_us - ref_device_));
    // A delay burst only raises diff; a jump moves it either way and stays.
    if (back || std::fabs(err) > static_cast<double>(p_.jump_us)) {
      if (back || ++disagree_ >= p_.jump_confirm) {
        ++jumps_;
        Reset();
        last_out_ = std::numeric_limits<int64_t>::min();
      }
    } else {
      disagree_ = 0;
    }
  }
  const int64_t bin_us = std::max<int64_t>(1, static_cast<int64_t>(p_.bin_s * 1e6));
  const int64_t index = device_us >= 0 ? device_us / bin_us : -((-device_us + bin_us - 1) / bin_us);
  if (bins_.empty() || bins_.back().index != index) {
    bins_.push_back({index, device_us, diff});
  } else if (diff < bins_.back().diff) {
    bins_.back().device = device_us;
    bins_.back().diff = diff;
  }
  const int64_t keep = std::max<int64_t>(2, static_cast<int64_t>(p_.window_s / std::max(p_.bin_s, 1e-6)));
  while (static_cast<int64_t>(bins_.size()) > keep) bins_.pop_front();
  if (!have_ || disagree_ == 0) Fit();
  int64_t out = ToHost(device_us);
  // Monotonic: a newer sample never maps before an older one (the fit moves as minima arrive).
  if (samples_ > 1 && device_us >= last_device_ && last_out_ != std::numeric_limits<int64_t>::min())
    out = std::max(out, last_out_ + 1);
  last_device_ = device_us;
  last_out_ = out;
  return out;
}

// ---------------------------------------------------------------------------------------------
// MagResampler

void MagResampler::AddInertial(int64_t t, Vec3 gyro, Vec3 accel) {
  pending_.push_back({t, gyro, accel});
  history_.push_back({t, gyro, accel});
}

void MagResampler::AddMag(int64_t t, Vec3 mag) {
  if (!mags_.empty() && t <= mags_.back().t) return;  // out of order or repeated: not a new field
  mags_.push_back({t, mag});
  while (mags_.size() > 100000) mags_.pop_front();  // a bound when no inertial sample comes at all
}

MagResampler::Out MagResampler::Complete(const In& s, bool waited_out) {
  Out o{s.t, s.gyro, s.accel, {NAN, NAN, NAN}};
  // Bracketing magnetometer samples: interpolate.
  for (size_t k = 1; k < mags_.size(); ++k) {
    const Mag& a = mags_[k - 1];
    const Mag& b = mags_[k];
    if (a.t <= s.t && s.t <= b.t) {
      const double f = b.t > a.t ? static_cast<double>(s.t - a.t) / static_cast<double>(b.t - a.t) : 0;
      o.mag = a.m + f * (b.m - a.m);
      o.mag_interpolated = true;
      ++interpolated_;
      return o;
    }
  }
  if (!mags_.empty() && mags_.back().t == s.t) {
    o.mag = mags_.back().m;
    o.mag_interpolated = true;
    ++interpolated_;
    return o;
  }
  // No later magnetometer sample (yet): carry the newest earlier one to s.t with the gyro.
  const Mag* last = nullptr;
  for (const Mag& m : mags_)
    if (m.t <= s.t) last = &m;
  if (waited_out && last && s.t - last->t <= p_.max_age_us) {
    Quat q{};  // sensor at last->t -> sensor at s.t
    int64_t t_prev = last->t;
    for (const In& h : history_) {
      if (h.t <= last->t) continue;
      if (h.t > s.t) break;
      q = Normalized(q * FromRotationVector(1e-6 * static_cast<double>(h.t - t_prev) * h.gyro));
      t_prev = h.t;
    }
    o.mag = RotateInverse(q, last->m);  // a world-fixed field in the turned sensor's frame
    o.mag_carried = true;
    ++carried_;
    return o;
  }
  ++without_;
  return o;
}

std::vector<MagResampler::Out> MagResampler::Take(int64_t now_us, bool flush) {
  std::vector<Out> out;
  while (!pending_.empty()) {
    const In& s = pending_.front();
    const bool later_mag = !mags_.empty() && mags_.back().t >= s.t;
    const bool waited_out = flush || now_us - s.t >= p_.max_latency_us;
    if (!later_mag && !waited_out) break;  // wait for the next magnetometer sample
    out.push_back(Complete(s, waited_out));
    pending_.pop_front();
  }
  // Magnetometer samples: from the newest one at or before the oldest waiting inertial sample (the
  // one a carry or an interpolation may need), and at least the last one.
  const int64_t oldest = pending_.empty() ? now_us : pending_.front().t;
  while (mags_.size() > 1 && mags_[1].t <= oldest) mags_.pop_front();
  // Gyro history only as far back as the oldest magnetometer sample kept.
  // (bounded by max_age too: a magnetometer that stopped must not make it grow).
  int64_t keep_from = mags_.empty() ? (pending_.empty() ? now_us : pending_.front().t) : mags_.front().t;
  keep_from = std::max(keep_from, std::min(pending_.empty() ? now_us : pending_.front().t, now_us) - 2 * p_.max_age_us);
  while (!history_.empty() && history_.front().t < keep_from && history_.size() > 1) history_.pop_front();
  return out;
}

}  // namespace mocap::sensor
