#include "mocap/fusion/wearer_tracker.h"
#include "mocap/common/limits.h"

#include <algorithm>
#include <cmath>

namespace mocap::fusion {

namespace {
// now - t without overflow, whatever the caller's now is.
int64_t Age(int64_t now, int64_t t) {
  int64_t d = 0;
  if (__builtin_sub_overflow(now, t, &d)) return now < t ? INT64_MIN : INT64_MAX;
  return d;
}
}  // namespace

WearerTracker::WearerTracker(const body::BodyDimensions& body, const TrackerParams& params)
    : body_(body), params_(params) {
  params_.attitude.frame = EarthFrame::kNed;
  params_.attitude.Validate();
}

WearerTracker::Order WearerTracker::Classify(Seg& g, int64_t seq, int64_t utime) {
  if (g.last_seq < 0) return Order::kInWindow;
  // seen_seq >= last_seq: the newest in-order seq that arrived, accepted or malformed.
  if (seq == g.seen_seq || seq == g.last_seq) return Order::kDuplicate;
  const int64_t dseq = seq - g.seen_seq, dt = utime - g.last_utime;  // no overflow: both bounded
  const int64_t window_us = static_cast<int64_t>(params_.time_window * 1e6);
  if (dseq > 0 && dseq <= params_.seq_window && dt > 0 && dt <= window_us) return Order::kInWindow;
  if (seq < g.seen_seq && seq < params_.restart_seq && dt > 0) return Order::kRestart;
  // Out of the window: a candidate for a new base, taken when resync_after of them follow each
  // other.
  const bool follows = g.cand_count > 0 && seq > g.cand_seq && seq - g.cand_seq <= 16 && utime > g.cand_utime &&
                       utime - g.cand_utime <= 1000000;
  g.cand_count = follows ? g.cand_count + 1 : 1;
  g.cand_seq = seq;
  g.cand_utime = utime;
  return g.cand_count >= params_.resync_after ? Order::kResync : Order::kReject;
}

SampleResult WearerTracker::Add(Segment s, const SegmentSample& x) {
  Seg& g = seg_[static_cast<int>(s)];
  if (x.utime < 0 || x.utime > kMaxSampleUtime || x.seq < 0) {
    ++counters_.malformed;
    return SampleResult::kMalformed;
  }
  // Beyond any worn sensor's range (mocap::limits) is as malformed as NaN: never integrated.
  const bool values_ok = IsFinite(x.gyro) && IsFinite(x.accel) && Norm(x.accel) > 0 &&
                         limits::Within(x.gyro, limits::kMaxGyroRadS) && limits::Within(x.accel, limits::kMaxAccelMs2);
  const int64_t prev_cand_utime = g.cand_utime;
  const Order order = Classify(g, x.seq, x.utime);
  if (order == Order::kDuplicate) {
    ++counters_.duplicate;
    return SampleResult::kDuplicate;
  }
  if (order == Order::kReject) {
    ++counters_.out_of_order;
    return SampleResult::kOutOfOrder;
  }
  if (!values_ok) {
    // It arrived, in order: its seq is no loss; its values are never integrated.
    ++counters_.malformed;
    if (order == Order::kInWindow && x.seq > g.seen_seq) {
      if (g.last_seq >= 0) counters_.lost += x.seq - g.seen_seq - 1;
      g.seen_seq = x.seq;
    }
    return SampleResult::kMalformed;
  }
  double dt = 0;
  switch (order) {
    case Order::kInWindow:
      if (g.last_seq >= 0) {
        counters_.lost += x.seq - g.seen_seq - 1;
        dt = 1e-6 * static_cast<double>(x.utime - g.last_utime);
      }
      break;
    case Order::kRestart: {
      ++counters_.sensor_restarts;
      dt = 1e-6 * static_cast<double>(x.utime - g.last_utime);
      // Lost: what the gap would have held at the sensor's rate (the daemon was down, then its new
      // run's first samples may not have arrived either).
      if (g.dt_avg > 0) counters_.lost += std::max<int64_t>(0, std::llround(dt / g.dt_avg) - 1);
      break;
    }
    case Order::kResync:
      ++counters_.resyncs;  // (the candidates before this one were rejected: out of order)
      dt = prev_cand_utime >= 0 ? 1e-6 * static_cast<double>(x.utime - prev_cand_utime) : 0;
      break;
    default:
      break;
  }
  g.cand_count = 0;
  if (!g.filter || dt > params_.max_dt || dt < 0) {
    // First sample, or back after a long silence: start the filter again from this sample.
    if (g.filter) ++counters_.restarts;
    g.filter = std::make_unique<AttitudeEstimator>(params_.attitude);
    if (g.restore_bias) {  // a restarted process: the bias this sensor had
      g.filter->SetBias(g.restore_bias->bias, g.restore_bias->sigma);
      g.restore_bias.reset();
    }
    g.first_utime = x.utime;
    dt = 0;
    g.motion = 0;
    g.hist_n = 0;
  }
  if (dt > 0 && order == Order::kInWindow && x.seq == g.last_seq + 1)
    g.dt_avg = g.dt_avg > 0 ? 0.99 * g.dt_avg + 0.01 * dt : dt;
  if (x.gyro_saturated) g.filter->MarkGyroSaturated();
  g.filter->SetLinearAcceleration(lin_acc_filter_);
  g.filter->Update(x.gyro, x.accel, x.mag, dt);
  g.last_rate = x.gyro - g.filter->bias();
  const double rate = Norm(g.last_rate);
  g.motion = std::max(rate, g.motion * (dt > 0 ? std::exp(-dt / 0.5) : 1.0));
  g.last_seq = x.seq;
  g.seen_seq = x.seq;
  g.last_utime = x.utime;
  g.hist_t[static_cast<size_t>(g.hist_next)] = x.utime;
  g.hist_q[static_cast<size_t>(g.hist_next)] = g.filter->OrientationNed();
  g.hist_f[static_cast<size_t>(g.hist_next)] = x.accel;
  g.hist_next = (g.hist_next + 1) % kHistory;
  g.hist_n = std::min(g.hist_n + 1, kHistory);
  ++g.samples;
  ++counters_.received;
  return SampleResult::kAccepted;
}

std::optional<Quat> WearerTracker::SensorOrientation(Segment s) const {
  const Seg& g = seg_[static_cast<int>(s)];
  if (!g.filter) return std::nullopt;
  // Magnetic NED -> true NED: the magnetic north is `declination` east of true north.
  return body::HeadingRotation(params_.declination) * g.filter->OrientationNed();
}

uint32_t WearerTracker::FilterFlags(Segment s) const {
  const Seg& g = seg_[static_cast<int>(s)];
  return g.filter ? g.filter->flags() : 0u;
}

Vec3 WearerTracker::GyroBias(Segment s) const {
  const Seg& g = seg_[static_cast<int>(s)];
  return g.filter ? g.filter->bias() : Vec3{0, 0, 0};
}

std::array<std::optional<Quat>, body::kSegments> WearerTracker::Sensors() const {
  std::array<std::optional<Quat>, body::kSegments> q;
  for (int i = 0; i < body::kSegments; ++i) q[i] = SensorOrientation(static_cast<Segment>(i));
  return q;
}

bool WearerTracker::AlignToHinge(Segment parent, Segment child, const std::vector<Vec3>& g_parent,
                                 const std::vector<Vec3>& g_child, body::HingeAxes* axes) {
  const auto y1 = alignment_.LateralAxisInSensor(parent), y2 = alignment_.LateralAxisInSensor(child);
  if (!alignment_.captured() || !y1 || !y2) return false;
  const auto h = body::EstimateHingeAxes(g_parent, g_child, *y1, *y2);
  if (!h) return false;
  alignment_.AlignToHinge(parent, h->j1);
  alignment_.AlignToHinge(child, h->j2);
  if (axes) *axes = *h;
  return true;
}

void WearerTracker::SetLinearAcceleration(Vec3 a_W) {
  // The filters' north is magnetic: the same vector in their frame.
  lin_acc_filter_ = Rotate(Conj(body::HeadingRotation(params_.declination)), a_W);
}

int WearerTracker::CaptureReferencePose(double heading, const body::StandingPosture& posture) {
  const auto q = Sensors();
  alignment_.Capture(q, heading, posture.Pose());
  int n = 0;
  for (const auto& x : q) n += x.has_value();
  return n;
}

void WearerTracker::AlignHeading(double heading) { alignment_.AlignHeading(Sensors(), heading); }

std::string WearerTracker::Moving(double max_rate) const {
  std::string why;
  for (int i = 0; i < body::kSegments; ++i) {
    const Seg& g = seg_[i];
    if (!g.filter || g.motion <= max_rate) continue;
    char b[96];
    std::snprintf(b, sizeof b, "%s%s turning at %.0f deg/s", why.empty() ? "" : ", ",
                  std::string(SegmentName(static_cast<Segment>(i))).c_str(), g.motion * 180 / M_PI);
    why += b;
  }
  return why;
}

TrackerSnapshot WearerTracker::Snapshot() const {
  TrackerSnapshot s;
  s.captured = alignment_.captured();
  s.heading = alignment_.heading();
  s.offsets = alignment_.offsets();
  for (int i = 0; i < body::kSegments; ++i) {
    const Seg& g = seg_[i];
    if (g.filter) s.bias[i] = TrackerSnapshot::Bias{g.filter->bias(), g.filter->bias_sigma() / std::sqrt(3.0)};  // per axis
    else if (g.restore_bias) s.bias[i] = g.restore_bias;
  }
  s.counters = counters_;
  return s;
}

void WearerTracker::Restore(const TrackerSnapshot& s) {
  if (s.captured) alignment_.Restore(s.offsets, s.heading);
  counters_ = s.counters;
  for (int i = 0; i < body::kSegments; ++i) {
    Seg& g = seg_[i];
    if (!s.bias[i]) continue;
    if (g.filter) g.filter->SetBias(s.bias[i]->bias, s.bias[i]->sigma);
    else g.restore_bias = s.bias[i];
  }
}

void WearerTracker::ResetFilters() {
  for (auto& g : seg_) {
    g.filter.reset();
    g.last_utime = -1;
    g.hist_n = 0;
    // The next sample starts the sequence again (else the window would reject it as a jump).
    g.last_seq = g.seen_seq = -1;
    g.cand_count = 0;
  }
}

PostureOut WearerTracker::Posture(int64_t now, Vec3 root) const {
  PostureOut p;
  const auto sensors = Sensors();
  // Stale segments keep their last orientation (the filter is not advanced), so the pose holds.
  p.q_WS = alignment_.Pose(sensors);
  p.joints = body_.Forward(p.q_WS, root);
  for (int i = 0; i < body::kSegments; ++i) {
    const Seg& g = seg_[i];
    if (!g.filter) {
      p.state[i] = SegmentState::kUntracked;
      p.age_us[i] = -1;
      continue;
    }
    p.age_us[i] = Age(now, g.last_utime);
    p.newest_utime = std::max(p.newest_utime, g.last_utime);
    p.state[i] = StateOf(static_cast<Segment>(i), now);
  }
  return p;
}

WearerTracker::Bracket WearerTracker::HistoryAt(const Seg& g, int64_t t) {
  // Newest first: k = 0 is the newest sample.
  auto at = [&](int k) { return static_cast<size_t>((g.hist_next - 1 - k + 2 * kHistory) % kHistory); };
  if (t >= g.hist_t[at(0)]) return {at(0), at(0), 0.0, true};
  for (int k = 1; k < g.hist_n; ++k) {
    const int64_t t0 = g.hist_t[at(k)], t1 = g.hist_t[at(k - 1)];
    if (t >= t0) return {at(k), at(k - 1), t1 > t0 ? static_cast<double>(t - t0) / static_cast<double>(t1 - t0) : 1.0, false};
  }
  // Older than what is kept: the oldest kept (a posture is never asked that far back).
  return {at(g.hist_n - 1), at(g.hist_n - 1), 0.0, false};
}

Vec3 WearerTracker::AccelerationAt(Segment s, int64_t t) const {
  const Seg& g = seg_[static_cast<int>(s)];
  int64_t age = 0;
  bool predicted = false;
  const std::optional<Quat> q = SensorAt(g, t, &age, &predicted);
  if (!q) return {NAN, NAN, NAN};
  const Bracket b = HistoryAt(g, t);
  const Vec3 f = (1 - b.w) * g.hist_f[b.before] + b.w * g.hist_f[b.after];
  return Rotate(*q, f) + Vec3{0, 0, kGravity};
}

std::optional<Quat> WearerTracker::SensorAt(const Seg& g, int64_t t, int64_t* age, bool* predicted) const {
  *age = -1;
  *predicted = false;
  if (!g.filter || g.hist_n == 0) return std::nullopt;
  const Quat decl = body::HeadingRotation(params_.declination);
  const Bracket b = HistoryAt(g, t);
  if (b.newest) {
    *age = Age(t, g.hist_t[b.before]);
    const double ahead = 1e-6 * static_cast<double>(*age);
    if (*age > 0 && ahead <= params_.predict_max) {  // carried forward with its own gyro: at t
      *predicted = true;
      *age = 0;
      return decl * Normalized(g.hist_q[b.before] * FromRotationVector(ahead * g.last_rate));
    }
    return decl * g.hist_q[b.before];
  }
  *age = 0;
  return decl * Slerp(g.hist_q[b.before], g.hist_q[b.after], b.w);
}

PostureOut WearerTracker::PostureAt(int64_t t, int64_t now, Vec3 root) const {
  PostureOut p;
  std::array<std::optional<Quat>, body::kSegments> sensors;
  for (int i = 0; i < body::kSegments; ++i) {
    const Seg& g = seg_[i];
    bool predicted = false;
    sensors[i] = SensorAt(g, t, &p.age_us[i], &predicted);
    p.predicted = p.predicted || predicted;
    p.state[i] = StateOf(static_cast<Segment>(i), now);
    if (!g.filter) p.age_us[i] = -1;
  }
  p.q_WS = alignment_.Pose(sensors);
  p.joints = body_.Forward(p.q_WS, root);
  p.newest_utime = t;
  return p;
}

int64_t WearerTracker::LiveInstant(int64_t now, bool oldest) const {
  int64_t t = -1;
  for (int i = 0; i < body::kSegments; ++i) {
    const SegmentState st = StateOf(static_cast<Segment>(i), now);
    if (st == SegmentState::kUntracked || st == SegmentState::kStale) continue;
    t = t < 0 ? seg_[i].last_utime : oldest ? std::min(t, seg_[i].last_utime) : std::max(t, seg_[i].last_utime);
  }
  return t;
}

std::optional<Quat> WearerTracker::SegmentOrientation(Segment s) const {
  const auto q = SensorOrientation(s);
  if (!q) return std::nullopt;
  return alignment_.has_sensor(s) ? *q * alignment_.offset(s) : *q;
}

SegmentState WearerTracker::StateOf(Segment s, int64_t now) const {
  const Seg& g = seg_[static_cast<int>(s)];
  if (!g.filter) return SegmentState::kUntracked;
  if (Age(now, g.last_utime) > static_cast<int64_t>(params_.stale_timeout * 1e6)) return SegmentState::kStale;
  if (!alignment_.has_sensor(s) || g.last_utime - g.first_utime < static_cast<int64_t>(params_.settle_time * 1e6))
    return SegmentState::kInitialising;
  return SegmentState::kTracked;
}

}  // namespace mocap::fusion
