#pragma once
// Motion of one sensor over time (pure): what the simulator turns into readings.
#include <memory>
#include <vector>

#include "mocap/common/quat.h"
#include "mocap/sensor/bvh.h"

namespace mocap::sensor {

/// Truth at one instant, NED world W, sensor frame S.
struct MotionState {
  Quat q_WS;      // orientation of the sensor in W
  Vec3 w_S;       // angular velocity of S in W, expressed in S, rad/s
  Vec3 a_W;       // acceleration of the sensor point in W (gravity not included), m/s^2
  Vec3 p_W;       // position of the sensor point, m
};

class Motion {
 public:
  virtual ~Motion() = default;
  virtual MotionState At(double t) const = 0;
  /// Length of the motion, s (it holds or repeats after that, see each source).
  virtual double duration() const = 0;
};

/// A fixed pose.
class StaticMotion final : public Motion {
 public:
  explicit StaticMotion(const Quat& q_WS, Vec3 p_W = {}) : q_(q_WS), p_(p_W) {}
  MotionState At(double) const override { return {q_, {}, {}, p_}; }
  double duration() const override { return 0; }

 private:
  Quat q_;
  Vec3 p_;
};

/// A scripted sequence of constant-rate rotations about sensor axes, with holds in between (a
/// turntable or tilt table). After the last step the pose holds.
class ScriptedMotion final : public Motion {
 public:
  struct Step {
    double duration;  // s
    Vec3 axis_S;      // rotation axis in the sensor frame (unit); zero = hold
    double rate;      // rad/s
  };
  ScriptedMotion(const Quat& q0, std::vector<Step> steps);
  MotionState At(double t) const override;
  double duration() const override { return t_.back(); }
  const std::vector<Step>& steps() const { return steps_; }

  /// The paper's tilt-table test: `initial_rest` s, then for each axis x, y, z `repetitions`
  /// excursions of +angle and back at `rate`, each followed by a rest of `rest` s.
  static ScriptedMotion TiltTable(const Quat& q0, double angle = 45 * M_PI / 180,
                                  double rate = 10 * M_PI / 180, double rest = 17.5,
                                  int repetitions = 3, double initial_rest = 20);

 private:
  Quat q0_;
  std::vector<Step> steps_;
  std::vector<double> t_;   // start time of each step, plus the end
  std::vector<Quat> q_;     // orientation at the start of each step, plus the end
};

/// One joint (segment) of a BVH clip: orientation of the joint frame and the motion of a point
/// `offset_J` (m, joint frame) on it. Frame 0 of CMU clips (a T-pose) is skipped when
/// `skip_first_frame`. Orientation is interpolated by slerp, the point by Catmull-Rom (continuous
/// velocity); after the end the clip plays backwards and forwards again (continuous pose).
/// The point's positions are low-passed (Gaussian, `smoothing_s` standard deviation) before they
/// are differentiated: optical marker jitter of a millimetre, differentiated twice at 120 fps, gives
/// accelerations of 100 g that no body has (measured on CMU clips: RMS 76-185 m/s^2 unsmoothed).
/// 20 ms keeps human motion (gain 0.82 at 5 Hz, 0.45 at 10 Hz) and removes the jitter.
class BvhMotion final : public Motion {
 public:
  BvhMotion(const BvhClip& clip, int joint, Vec3 offset_J, bool skip_first_frame = true,
            double unit_m = 0.0564444, double smoothing_s = 0.02);
  /// From poses already sampled every `dt` s (orientation of the frame, position of the point).
  BvhMotion(std::vector<Quat> q_W, std::vector<Vec3> p_W, double dt, double smoothing_s = 0.02);
  MotionState At(double t) const override;
  double duration() const override { return (q_.size() - 1) * dt_; }

 private:
  void Init(double smoothing_s);
  double Fold(double t) const;
  Vec3 PaddedPoint(long k) const;
  std::vector<Quat> q_;
  std::vector<Vec3> p_;
  double dt_;
};

/// A sequence of segments, each a constant or scripted body rate, integrated finely (1 ms) from a
/// start orientation; after the end the pose holds. Built by the factories below.
class SegmentedMotion final : public Motion {
 public:
  struct Segment {
    double duration;                 // s
    Vec3 rate_S;                     // constant body rate, rad/s (ignored when tumble)
    bool tumble = false;             // a scripted rate that sweeps the sensor through all directions
  };
  SegmentedMotion(const Quat& q0, std::vector<Segment> segments);
  MotionState At(double t) const override;
  double duration() const override { return t_end_; }

  /// The full guided calibration session as mocap-calibrate asks for it, with the default timing:
  /// 10 s still; the six positions (+X, -X, +Y, -Y, +Z, -Z up), 7 s each with 3 s transitions;
  /// one 360 deg turn about +X, +Y, +Z (4 s still, 4 s turning, 4 s still); 60 s of tumbling; 8 s
  /// still for the field reference.
  static SegmentedMotion CalibrationSession();

 private:
  double dt_ = 0.001;
  std::vector<Quat> q_;  // at every dt_
  std::vector<Vec3> w_;  // body rate over [k dt, (k+1) dt)
  double t_end_ = 0;
};

/// A random smooth motion (deterministic from the seed), for filter stress tests: a sensor held
/// still, then moved - turned and carried - with pauses. While it moves, each axis's body rate is
/// a sum of six sinusoids at random frequencies in [0.02, rate_band_hz] Hz (random phases,
/// `rate_rms_dps` RMS over the three axes) and each axis of its position a sum of four at
/// [0.02, translation_band_hz] Hz (`translation_m` RMS per axis); both are multiplied by an
/// envelope that is 0 while still and 1 while moving, with raised-cosine ramps, so rate,
/// velocity and acceleration are continuous and the acceleration exact (the product rule, no
/// numerical derivative). The orientation is the rate integrated every 0.5 ms (exponential at
/// the interval's midpoint rate). After `duration` the pose holds.
class RandomMotion final : public Motion {
 public:
  struct Options {
    double duration = 120;          // s
    double rest_start = 10;         // s still at the start
    double rate_rms_dps = 60;       // deg/s RMS while moving
    double rate_band_hz = 1.0;      // highest frequency of the body rate, Hz
    double translation_m = 0.0;     // RMS position excursion per axis while moving, m
    double translation_band_hz = 0.5;
    double pause_every = 0;         // s of motion between pauses (0: none)
    double pause_length = 3;        // s
    double ramp = 1;                // s of each raised-cosine ramp
    Vec3 start_W;                   // m
    Quat q0;                        // orientation at the start
    uint64_t seed = 1;
  };
  explicit RandomMotion(const Options& o);
  MotionState At(double t) const override;
  double duration() const override { return o_.duration; }
  /// The envelope (0 still, 1 moving) and its first two derivatives at t.
  void Envelope(double t, double* e, double* de, double* dde) const;

 private:
  struct Wave { double a, w, phi; };  // a sin(w t + phi)
  Vec3 Rate(double t) const;
  Options o_;
  std::vector<Wave> rate_[3], pos_[3];
  std::vector<double> on_, off_;  // the moving intervals [on, off)
  double dt_ = 0.0005;
  std::vector<Quat> q_;
};

}  // namespace mocap::sensor
