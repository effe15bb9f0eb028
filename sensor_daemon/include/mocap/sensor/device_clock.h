#pragma once
// Real sample streams (pure: no clock is read; the caller passes the host receive time).
//
// DeviceClock maps a device's own sample clock (x-IMU3, Xsens, an IIO buffer's timestamps: us
// since its power-on) to host time (us since the Unix epoch) from (device time, host receive time)
// pairs. The receive time is the true time plus a transport delay that is never negative and grows
// in bursts (USB packets, Wi-Fi, a loaded host), so host - device = offset + drift * t + delay:
// the LOWER envelope of host - device is the clock relation. The estimator keeps the minimum of
// host - device per `bin_s` of device time over the last `window_s`, fits a line through those
// minima (least squares: bursts only raise a bin, they never lower it), clamps the drift to
// +-max_drift_ppm, and maps device time through it: output times are monotonic. A device clock
// that goes back (a reboot) or disagrees with the fit by more than `jump_us` for `jump_confirm`
// samples in a row starts the estimate again (counted in jumps()).
//
// MagResampler gives every inertial sample a magnetometer value when the magnetometer runs at its
// own, lower rate with its own timestamps (x-IMU3: 20 Hz beside 50-400 Hz inertial): linear
// interpolation between the magnetometer samples that bracket the inertial sample's time; when
// the next magnetometer sample has not come within `max_latency_us` (live), the last one is
// carried to the inertial sample's time by rotating it with the gyro integrated since (a field
// fixed in the world, seen from a turning sensor), and past `max_age_us` the sample has no
// magnetometer (NaN: 6D for it). A stale field is never used as a new one.
#include <cstdint>
#include <deque>
#include <vector>

#include "mocap/common/quat.h"

namespace mocap::sensor {

class DeviceClock {
 public:
  struct Params {
    double window_s = 30;        // the fit's span of device time
    double bin_s = 1.0;          // one minimum per bin
    double max_drift_ppm = 500;  // crystal oscillators: tens of ppm; beyond is not a clock drift
    int64_t jump_us = 500000;    // a disagreement this large is a jump, not a delay burst
    int jump_confirm = 5;        // ... when it lasts this many samples
  };
  DeviceClock() = default;
  explicit DeviceClock(Params p) : p_(p) {}

  /// One (device time, host receive time) pair; returns the sample's host time.
  int64_t Update(int64_t device_us, int64_t host_us);
  /// The host time of device_us by the current estimate (0 before the first Update).
  int64_t ToHost(int64_t device_us) const;

  double drift_ppm() const { return drift_ * 1e6; }
  /// host - device at the newest device time, us (the clock offset; delays excluded).
  double offset_us() const;
  int64_t jumps() const { return jumps_; }
  int64_t samples() const { return samples_; }

 private:
  struct Bin {
    int64_t index;     // floor(device / bin)
    int64_t device;    // device time of the minimum
    int64_t diff;      // host - device, its minimum
  };
  void Fit();
  void Reset();
  Params p_;
  std::deque<Bin> bins_;
  int64_t ref_device_ = 0;  // the fit: host = device + off_ + drift_ * (device - ref_device_)
  double off_ = 0, drift_ = 0;
  bool have_ = false;
  int64_t last_device_ = 0, last_out_ = 0;
  int64_t jumps_ = 0, samples_ = 0;
  int disagree_ = 0;
};

class MagResampler {
 public:
  struct Params {
    int64_t max_latency_us = 60000;  // how long an inertial sample may wait for the next magnetometer sample
    int64_t max_age_us = 250000;     // a carried field older than this is not used (NaN)
  };
  struct Out {
    int64_t t_us;
    Vec3 gyro, accel, mag;  // mag NaN: none for this sample
    bool mag_interpolated = false, mag_carried = false;
  };
  MagResampler() = default;
  explicit MagResampler(Params p) : p_(p) {}

  /// Samples of each stream in their own time order (device time, us; gyro rad/s).
  void AddInertial(int64_t t_us, Vec3 gyro, Vec3 accel);
  void AddMag(int64_t t_us, Vec3 mag);
  /// Inertial samples that can be completed now (in time order). `now_us`: the newest time known
  /// (live: the newest sample of either stream); flush = the stream ended: complete everything.
  std::vector<Out> Take(int64_t now_us, bool flush = false);

  int64_t interpolated() const { return interpolated_; }
  int64_t carried() const { return carried_; }
  int64_t without_mag() const { return without_; }

 private:
  struct In {
    int64_t t;
    Vec3 gyro, accel;
  };
  struct Mag {
    int64_t t;
    Vec3 m;
  };
  Out Complete(const In& s, bool may_wait_over);
  Params p_;
  std::deque<In> pending_;
  std::deque<Mag> mags_;            // the newest few magnetometer samples
  std::deque<In> history_;          // inertial samples since the oldest kept magnetometer sample (gyro carry)
  int64_t interpolated_ = 0, carried_ = 0, without_ = 0;
};

}  // namespace mocap::sensor
