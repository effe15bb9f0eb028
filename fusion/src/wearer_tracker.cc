#include "mocap/fusion/wearer_tracker.h"

namespace mocap::fusion {

WearerTracker::WearerTracker(const BodyDimensions& body, const TrackerParams& params)
    : body_(body), params_(params) {
  params_.attitude.frame = EarthFrame::kNed;
  params_.attitude.Validate();
}

SampleResult WearerTracker::Add(Segment s, const SegmentSample& x) {
  Seg& g = seg_[static_cast<int>(s)];
  if (!IsFinite(x.gyro) || !IsFinite(x.accel) || !(Norm(x.accel) > 0)) {
    ++counters_.malformed;
    return SampleResult::kMalformed;
  }
  if (g.last_seq >= 0) {
    if (x.seq == g.last_seq) {
      ++counters_.duplicate;
      return SampleResult::kDuplicate;
    }
    if (x.seq < g.last_seq || x.utime <= g.last_utime) {
      ++counters_.out_of_order;
      return SampleResult::kOutOfOrder;
    }
    if (x.seq > g.last_seq + 1) counters_.lost += x.seq - g.last_seq - 1;
  }
  double dt = 0;
  if (g.last_utime >= 0) dt = 1e-6 * static_cast<double>(x.utime - g.last_utime);
  if (!g.filter || dt > params_.max_dt) {
    // First sample, or back after a long silence: start the filter again from this sample.
    if (g.filter) ++counters_.restarts;
    g.filter = std::make_unique<AttitudeEstimator>(params_.attitude);
    g.first_utime = x.utime;
    dt = 0;
  }
  if (x.gyro_saturated) g.filter->MarkGyroSaturated();
  g.filter->SetLinearAcceleration(lin_acc_filter_);
  g.filter->Update(x.gyro, x.accel, x.mag, dt);
  g.last_seq = x.seq;
  g.last_utime = x.utime;
  ++g.samples;
  ++counters_.received;
  return SampleResult::kAccepted;
}

std::optional<Quat> WearerTracker::SensorOrientation(Segment s) const {
  const Seg& g = seg_[static_cast<int>(s)];
  if (!g.filter) return std::nullopt;
  // Magnetic NED -> true NED: the magnetic north is `declination` east of true north.
  return HeadingRotation(params_.declination) * g.filter->OrientationNed();
}

uint32_t WearerTracker::FilterFlags(Segment s) const {
  const Seg& g = seg_[static_cast<int>(s)];
  return g.filter ? g.filter->flags() : 0u;
}

std::array<std::optional<Quat>, kSegments> WearerTracker::Sensors() const {
  std::array<std::optional<Quat>, kSegments> q;
  for (int i = 0; i < kSegments; ++i) q[i] = SensorOrientation(static_cast<Segment>(i));
  return q;
}

void WearerTracker::SetLinearAcceleration(Vec3 a_W) {
  // The filters' north is magnetic: the same vector in their frame.
  lin_acc_filter_ = Rotate(Conj(HeadingRotation(params_.declination)), a_W);
}

int WearerTracker::CaptureReferencePose(double heading) {
  const auto q = Sensors();
  alignment_.Capture(q, heading);
  int n = 0;
  for (const auto& x : q) n += x.has_value();
  return n;
}

void WearerTracker::AlignHeading(double heading) { alignment_.AlignHeading(Sensors(), heading); }

void WearerTracker::ResetFilters() {
  for (auto& g : seg_) {
    g.filter.reset();
    g.last_utime = -1;
  }
}

PostureOut WearerTracker::Posture(int64_t now, Vec3 root) const {
  PostureOut p;
  const auto sensors = Sensors();
  // Stale segments keep their last orientation (the filter is not advanced), so the pose holds.
  p.q_WS = alignment_.Pose(sensors);
  p.joints = body_.Forward(p.q_WS, root);
  for (int i = 0; i < kSegments; ++i) {
    const Seg& g = seg_[i];
    if (!g.filter) {
      p.state[i] = SegmentState::kUntracked;
      p.age_us[i] = -1;
      continue;
    }
    p.age_us[i] = now - g.last_utime;
    p.newest_utime = std::max(p.newest_utime, g.last_utime);
    p.state[i] = StateOf(static_cast<Segment>(i), now);
  }
  return p;
}

SegmentState WearerTracker::StateOf(Segment s, int64_t now) const {
  const Seg& g = seg_[static_cast<int>(s)];
  if (!g.filter) return SegmentState::kUntracked;
  if (now - g.last_utime > static_cast<int64_t>(params_.stale_timeout * 1e6)) return SegmentState::kStale;
  if (!alignment_.has_sensor(s) || g.last_utime - g.first_utime < static_cast<int64_t>(params_.settle_time * 1e6))
    return SegmentState::kInitialising;
  return SegmentState::kTracked;
}

}  // namespace mocap::fusion
