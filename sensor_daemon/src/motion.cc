#include "mocap/sensor/motion.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace mocap::sensor {

ScriptedMotion::ScriptedMotion(const Quat& q0, std::vector<Step> steps) : q0_(q0), steps_(std::move(steps)) {
  if (steps_.empty()) steps_.push_back({0.0, {}, 0.0});
  double t = 0;
  Quat q = q0_;
  for (const auto& s : steps_) {
    if (!(s.duration >= 0)) throw std::invalid_argument("ScriptedMotion: step duration must be >= 0");
    t_.push_back(t);
    q_.push_back(q);
    t += s.duration;
    q = Normalized(q * FromRotationVector(s.duration * s.rate * s.axis_S));
  }
  t_.push_back(t);
  q_.push_back(q);
}

MotionState ScriptedMotion::At(double t) const {
  if (t >= t_.back()) return {q_.back(), {}, {}, {}};
  if (t < 0) t = 0;
  const size_t i = static_cast<size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin()) - 1;
  const Step& s = steps_[i];
  const Vec3 w = s.rate * s.axis_S;
  return {Normalized(q_[i] * FromRotationVector((t - t_[i]) * w)), w, {}, {}};
}

ScriptedMotion ScriptedMotion::TiltTable(const Quat& q0, double angle, double rate, double rest,
                                         int repetitions, double initial_rest) {
  std::vector<Step> steps{{initial_rest, {}, 0.0}};
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const Vec3& a : axes)
    for (int r = 0; r < repetitions; ++r)
      for (double dir : {1.0, -1.0}) {
        steps.push_back({angle / rate, dir * a, rate});
        steps.push_back({rest, {}, 0.0});
      }
  return ScriptedMotion(q0, std::move(steps));
}

BvhMotion::BvhMotion(const BvhClip& clip, int joint, Vec3 offset_J, bool skip_first_frame, double unit_m,
                     double smoothing_s)
    : dt_(clip.frame_time) {
  if (joint < 0 || joint >= static_cast<int>(clip.joints.size()))
    throw std::invalid_argument("BvhMotion: no such joint");
  const int first = skip_first_frame && clip.frames.size() > 2 ? 1 : 0;
  for (int f = first; f < static_cast<int>(clip.frames.size()); ++f) {
    const auto pose = ForwardKinematics(clip, f, unit_m);
    Quat q = pose[joint].q_WJ;
    if (!q_.empty() && Dot(q, q_.back()) < 0) q = -1.0 * q;  // continuous sign for slerp
    q_.push_back(q);
    p_.push_back(pose[joint].p_W + Rotate(q, offset_J));
  }
  Init(smoothing_s);
}

BvhMotion::BvhMotion(std::vector<Quat> q_W, std::vector<Vec3> p_W, double dt, double smoothing_s)
    : q_(std::move(q_W)), p_(std::move(p_W)), dt_(dt) {
  if (q_.size() != p_.size() || !(dt > 0)) throw std::invalid_argument("BvhMotion: orientations and positions differ in number");
  for (size_t i = 1; i < q_.size(); ++i)
    if (Dot(q_[i], q_[i - 1]) < 0) q_[i] = -1.0 * q_[i];
  Init(smoothing_s);
}

void BvhMotion::Init(double smoothing_s) {
  if (q_.size() < 2) throw std::invalid_argument("BvhMotion: the clip needs at least two frames");
  if (smoothing_s > 0) {
    // Gaussian low-pass of the positions (a normalised kernel of +-3 sigma). The ends are padded by
    // odd reflection (p(-k) = 2 p(0) - p(k)), which keeps the velocity there: clamped ends would
    // stop a clip that starts in motion and add an impulse no body makes.
    const double sf = smoothing_s / dt_;
    const long r = static_cast<long>(std::ceil(3 * sf));
    std::vector<double> w(2 * r + 1);
    double wsum = 0;
    for (long k = -r; k <= r; ++k) wsum += (w[k + r] = std::exp(-0.5 * (k / sf) * (k / sf)));
    const long n = static_cast<long>(p_.size());
    std::vector<Vec3> out(p_.size());
    for (long i = 0; i < n; ++i) {
      Vec3 acc;
      for (long k = -r; k <= r; ++k) acc += w[k + r] * PaddedPoint(i + k);
      out[i] = (1.0 / wsum) * acc;
    }
    p_ = std::move(out);
  }
}

Vec3 BvhMotion::PaddedPoint(long k) const {
  const long n = static_cast<long>(p_.size());
  if (k < 0) return 2.0 * p_.front() - p_[static_cast<size_t>(std::min(-k, n - 1))];
  if (k >= n) return 2.0 * p_.back() - p_[static_cast<size_t>(std::max(2 * (n - 1) - k, 0L))];
  return p_[static_cast<size_t>(k)];
}


double BvhMotion::Fold(double t) const {
  const double d = duration();
  double u = std::fmod(std::max(t, 0.0), 2 * d);
  return u <= d ? u : 2 * d - u;
}

MotionState BvhMotion::At(double t_in) const {
  const double d = duration();
  const double u = Fold(t_in);
  const bool backwards = std::fmod(std::max(t_in, 0.0), 2 * d) > d;
  const size_t n = q_.size();
  size_t i = std::min(static_cast<size_t>(u / dt_), n - 2);
  const double s = std::clamp(u / dt_ - static_cast<double>(i), 0.0, 1.0);
  MotionState m;
  m.q_WS = Slerp(q_[i], q_[i + 1], s);
  // Constant body rate across a frame interval: exact for the slerp path.
  m.w_S = (1.0 / dt_) * ToRotationVector(Conj(q_[i]) * q_[i + 1]);
  // Catmull-Rom through p[i-1..i+2] (clamped at the ends): position and its second derivative.
  auto P = [&](long k) { return PaddedPoint(k); };  // odd reflection at the ends, as above
  const long k = static_cast<long>(i);
  const Vec3 p0 = P(k - 1), p1 = P(k), p2 = P(k + 1), p3 = P(k + 2);
  const double s2 = s * s, s3 = s2 * s;
  m.p_W = 0.5 * ((2.0 * p1) + (-1.0 * p0 + p2) * s + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * s2 +
                 (-1.0 * p0 + 3.0 * p1 - 3.0 * p2 + p3) * s3);
  m.a_W = (0.5 / (dt_ * dt_)) * (2.0 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) + 6.0 * s * (-1.0 * p0 + 3.0 * p1 - 3.0 * p2 + p3));
  if (backwards) m.w_S = -1.0 * m.w_S;  // velocity reverses; acceleration does not
  return m;
}

SegmentedMotion::SegmentedMotion(const Quat& q0, std::vector<Segment> segments) {
  Quat q = q0;
  q_.push_back(q);
  double t = 0;
  for (const auto& sg : segments) {
    const long n = std::lround(sg.duration / dt_);
    for (long k = 0; k < n; ++k) {
      Vec3 w = sg.rate_S;
      if (sg.tumble) {
        const double u = k * dt_;
        // Incommensurate frequencies: the sensor axes sweep through every direction.
        w = {1.1 * std::sin(0.61 * u), 0.9 * std::sin(0.37 * u + 1.0), 1.0 * std::cos(0.23 * u)};
      }
      w_.push_back(w);
      q = Normalized(q * FromRotationVector(dt_ * w));
      q_.push_back(q);
      t += dt_;
    }
  }
  w_.push_back({});
  t_end_ = t;
}

MotionState SegmentedMotion::At(double t) const {
  if (t <= 0) return {q_.front(), w_.front(), {}, {}};
  const size_t k = static_cast<size_t>(t / dt_);
  if (k + 1 >= q_.size()) return {q_.back(), {}, {}, {}};
  const double s = t / dt_ - static_cast<double>(k);
  return {Normalized(q_[k] * FromRotationVector(s * dt_ * w_[k])), w_[k], {}, {}};
}

SegmentedMotion SegmentedMotion::CalibrationSession() {
  // Poses: which sensor axis points up (NED up = -z). Start: +Z down (-Z up is the 6th pose).
  const Vec3 up{0, 0, -1};
  const Vec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::vector<Quat> poses;
  for (const Vec3& a : axes) poses.push_back(FromTwoVectors(a, up));  // q_WS with axis a -> up
  std::vector<Segment> segs;
  const Quat q0 = poses[5];  // -Z up: flat, as a board lies on a table
  Quat q = q0;
  segs.push_back({10.0, {}, false});
  auto go_to = [&](const Quat& target, double T) {
    const Vec3 r = ToRotationVector(Conj(q) * target);  // body-frame rotation
    segs.push_back({T, (1.0 / T) * r, false});
    q = target;
  };
  for (int i = 0; i < 6; ++i) {
    go_to(poses[i], 3.0);
    segs.push_back({7.0, {}, false});
  }
  for (int i = 0; i < 3; ++i) {
    segs.push_back({4.0, {}, false});
    segs.push_back({4.0, (M_PI / 2) * axes[2 * i], false});  // 360 deg in 4 s
    segs.push_back({4.0, {}, false});
  }
  segs.push_back({60.0, {}, true});
  segs.push_back({8.0, {}, false});
  return SegmentedMotion(q0, segs);
}

}  // namespace mocap::sensor

namespace mocap::sensor {

RandomMotion::RandomMotion(const Options& o) : o_(o) {
  if (!(o.duration > 0) || !(o.rest_start >= 0) || !(o.ramp > 0) || !(o.rate_band_hz > 0.02) ||
      !(o.translation_band_hz > 0.02) || !(o.pause_every >= 0) || !(o.pause_length >= 0))
    throw std::invalid_argument("RandomMotion: invalid options");
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u01(0, 1);
  const double rate_axis = o.rate_rms_dps * M_PI / 180 / std::sqrt(3.0);
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 6; ++i)  // RMS of a sum of n sines of amplitude a: a sqrt(n / 2)
      rate_[k].push_back({rate_axis / std::sqrt(3.0), 2 * M_PI * (0.02 + (o.rate_band_hz - 0.02) * u01(rng)),
                          2 * M_PI * u01(rng)});
    for (int i = 0; i < 4; ++i)
      pos_[k].push_back({o.translation_m / std::sqrt(2.0), 2 * M_PI * (0.02 + (o.translation_band_hz - 0.02) * u01(rng)),
                         2 * M_PI * u01(rng)});
  }
  for (double t = o.rest_start; t < o.duration;) {
    const double end = o.pause_every > 0 ? std::min(o.duration, t + o.pause_every) : o.duration;
    on_.push_back(t);
    off_.push_back(end);
    t = end + o.pause_length;
  }
  const size_t n = static_cast<size_t>(std::ceil(o.duration / dt_)) + 1;
  q_.reserve(n + 1);
  Quat q = Normalized(o.q0);
  q_.push_back(q);
  for (size_t i = 0; i < n; ++i) {
    q = Normalized(q * FromRotationVector(dt_ * Rate((i + 0.5) * dt_)));
    q_.push_back(q);
  }
}

void RandomMotion::Envelope(double t, double* e, double* de, double* dde) const {
  *e = *de = *dde = 0;
  for (size_t i = 0; i < on_.size(); ++i) {
    const double a = on_[i], b = off_[i];
    if (t < a || t >= b) continue;
    const double r = std::min(o_.ramp, 0.5 * (b - a));
    const double k = M_PI / r;
    if (t < a + r) {
      const double x = k * (t - a);
      *e = 0.5 * (1 - std::cos(x));
      *de = 0.5 * k * std::sin(x);
      *dde = 0.5 * k * k * std::cos(x);
    } else if (t > b - r) {
      const double x = k * (b - t);
      *e = 0.5 * (1 - std::cos(x));
      *de = -0.5 * k * std::sin(x);
      *dde = 0.5 * k * k * std::cos(x);
    } else {
      *e = 1;
    }
    return;
  }
}

Vec3 RandomMotion::Rate(double t) const {
  double e, de, dde;
  Envelope(t, &e, &de, &dde);
  if (e == 0) return {};
  double w[3];
  for (int k = 0; k < 3; ++k) {
    w[k] = 0;
    for (const Wave& s : rate_[k]) w[k] += s.a * std::sin(s.w * t + s.phi);
  }
  return e * Vec3{w[0], w[1], w[2]};
}

MotionState RandomMotion::At(double t) const {
  t = std::clamp(t, 0.0, o_.duration);
  const double x = t / dt_;
  const size_t i = std::min(static_cast<size_t>(x), q_.size() - 2);
  MotionState m;
  m.q_WS = Slerp(q_[i], q_[i + 1], x - i);
  m.w_S = Rate(t);
  double e, de, dde;
  Envelope(t, &e, &de, &dde);
  double p[3], a[3];
  for (int k = 0; k < 3; ++k) {
    double s = 0, ds = 0, dds = 0;
    for (const Wave& w : pos_[k]) {
      s += w.a * std::sin(w.w * t + w.phi);
      ds += w.a * w.w * std::cos(w.w * t + w.phi);
      dds -= w.a * w.w * w.w * std::sin(w.w * t + w.phi);
    }
    // still (e = 0) the sensor is at start_W: it is put back there for every pause
    p[k] = e * s;
    a[k] = dde * s + 2 * de * ds + e * dds;
  }
  m.p_W = o_.start_W + Vec3{p[0], p[1], p[2]};
  m.a_W = {a[0], a[1], a[2]};
  return m;
}

}  // namespace mocap::sensor
