#pragma once
// One wearer's sensors -> posture (pure: times are passed in, nothing is read from a clock).
// One AttitudeEstimator per segment that reports samples; sample bookkeeping per segment (lost by
// sequence gaps, duplicates, out of order, malformed); stale segments held and flagged; the
// sensor-to-segment alignment and the body model.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mocap/fusion/attitude_estimator.h"
#include "mocap/body/body_model.h"
#include "mocap/body/hinge_axis.h"

namespace mocap::fusion {

struct TrackerParams {
  AttitudeParams attitude;        // per-sensor filter parameters (frame is forced to NED)
  double stale_timeout = 0.25;    // s without a sample before a segment is held and flagged stale
  double settle_time = 1.0;       // s after a segment's first sample before it counts as tracked
  double max_dt = 0.5;            // s; a longer gap restarts the segment's filter
  /// Sequence and time window: a sample more than seq_window ahead of the last one, or more than
  /// time_window s after it, or behind it (not a restart), is out of order and rejected; when
  /// resync_after such samples in a row follow each other (consecutive seq, < 1 s apart) the
  /// segment resyncs to them (a sensor clock step, a host clock set): one wild sample cannot
  /// blind a segment or inflate `lost`.
  int64_t seq_window = 10000;
  double time_window = 10;        // s
  int resync_after = 3;
  /// A sample whose seq is below this, behind the last one, but later in time, is a restarted
  /// sensor (its daemon counts from 0 again): accepted at once and counted as a restart.
  int64_t restart_seq = 1000;
  /// Magnetic declination of the site, rad (east of true north). The filters' north is magnetic
  /// north; their orientations are turned by it about the vertical so that W's x axis is true north.
  double declination = 0;
  /// PostureAt: a segment whose newest sample is older than the instant is carried forward to it
  /// with its own bias-corrected gyro when at most this much older (s), else held. 0 = always held.
  double predict_max = 0;
};

/// One calibrated MARG sample of a segment (SI, sensor frame; mag NaN = none).
struct SegmentSample {
  int64_t utime = 0;  // acquisition time, us (0..kMaxSampleUtime, else malformed)
  int64_t seq = 0;    // >= 0, else malformed
  Vec3 gyro, accel, mag;
  bool gyro_saturated = false;  // marg_sample_t.FLAG_GYRO_SATURATED
};

enum class SampleResult { kAccepted, kDuplicate, kOutOfOrder, kMalformed };

/// The latest sample time a tracker accepts, us (2^53: year 2255 since the Unix epoch). Every
/// difference of two accepted times then fits easily in an int64.
constexpr int64_t kMaxSampleUtime = int64_t{1} << 53;

/// Segment states (body_posture_t.SEGMENT_* values).
enum class SegmentState : int8_t { kUntracked = 0, kTracked = 1, kStale = 2, kInitialising = 3 };

struct PostureOut {
  body::SegmentArray q_WS;  // segment orientations in W (NED)
  body::Joints joints;      // m, W
  std::array<SegmentState, body::kSegments> state{};
  /// Posture(now): now - the segment's newest sample. PostureAt(t): t - the time of the segment's
  /// orientation used: 0 when at t (interpolated, or carried forward with its gyro), > 0 when the
  /// segment is late (held at its newest sample, older than t). -1: the segment never reported.
  std::array<int64_t, body::kSegments> age_us{};
  int64_t newest_utime = 0;  // Posture: the newest sample used; PostureAt: t, the posture's instant
  bool predicted = false;    // PostureAt: some segment was carried forward to t (predict_max)
};

struct TrackerCounters {
  int64_t received = 0, lost = 0, duplicate = 0, out_of_order = 0, malformed = 0;
  int64_t restarts = 0;         // filter restarts after a gap longer than max_dt
  int64_t resyncs = 0;          // segments resynced to a new sequence/time base
  int64_t sensor_restarts = 0;  // restarted sensors recognised (seq started again)
  TrackerCounters& operator+=(const TrackerCounters& o) {
    received += o.received, lost += o.lost, duplicate += o.duplicate, out_of_order += o.out_of_order;
    malformed += o.malformed, restarts += o.restarts, resyncs += o.resyncs, sensor_restarts += o.sensor_restarts;
    return *this;
  }
};

/// What a restarted process must keep of a wearer (fusiond's state_file): the captured
/// alignment, each filter's gyro bias (slow to learn; the orientation itself is re-initialised from
/// the first samples, the wearer having moved meanwhile), the counters.
struct TrackerSnapshot {
  bool captured = false;
  double heading = 0;
  std::array<std::optional<Quat>, body::kSegments> offsets;
  struct Bias {
    Vec3 bias;
    double sigma = 0;
  };
  std::array<std::optional<Bias>, body::kSegments> bias;
  TrackerCounters counters;
};

class WearerTracker {
 public:
  WearerTracker(const body::BodyDimensions& body, const TrackerParams& params = {});

  /// Feeds one sample of segment s. Non-finite gyro/accel, a time outside 0..kMaxSampleUtime or a
  /// negative seq is malformed; a repeated sequence number a duplicate; an older one (or an older
  /// time) out of order; see TrackerParams for the window, resync and restart rules. Sequence gaps
  /// within the window count as lost (a malformed sample's seq is not lost: it arrived).
  SampleResult Add(Segment s, const SegmentSample& x);

  /// Eq. 26 for every segment that has a current orientation: the wearer stands in the reference
  /// pose facing heading_rad now. Returns the number of segments captured.
  /// `posture`: the standing posture the wearer holds (body::StandingPosture; Zero = the paper's).
  int CaptureReferencePose(double heading_rad = 0, const body::StandingPosture& posture = body::StandingPosture::Zero());
  /// Heading alignment: the wearer faces heading_rad now.
  void AlignHeading(double heading_rad);
  /// A known sensor mounting (SensorAlignment::SetKnownMounting): the segment is posed from its
  /// sensor with it from the first sample on, no capture needed.
  void SetKnownMounting(Segment s, const Quat& q_seg_sensor) { alignment_.SetKnownMounting(s, q_seg_sensor); }
  /// A segment's newest bias-corrected gyro rate, sensor frame, rad/s (zero before its first sample).
  Vec3 LastRate(Segment s) const { return seg_[static_cast<int>(s)].last_rate; }
  /// Functional calibration of the hinge between `parent` and `child` (a knee or an elbow,
  /// body/hinge_axis.h) from pairs of their sensors' rates at common instants (LastRate while the
  /// joint moves): both segments' lateral axes become the identified hinge axis. False (nothing
  /// changed) before a capture, without both sensors, or when the axis is not identified.
  bool AlignToHinge(Segment parent, Segment child, const std::vector<Vec3>& g_parent, const std::vector<Vec3>& g_child,
                    body::HingeAxes* axes = nullptr);
  /// Restart every segment's filter.
  void ResetFilters();
  /// "" when every tracked segment is still (its bias-corrected rotation rate has stayed below
  /// max_rate_rad_s over the last ~0.5 s), else which segment moves and how fast: a reference pose
  /// captured while the wearer moves is wrong for the whole session.
  std::string Moving(double max_rate_rad_s) const;
  TrackerSnapshot Snapshot() const;
  /// Restores a snapshot: the alignment and counters now, each bias when its segment's filter starts.
  void Restore(const TrackerSnapshot& s);
  /// Velocity aiding: the wearer's low-frequency linear acceleration, W (true NED), m/s^2, e.g.
  /// from its GNSS velocity (positioning::RootAcceleration). Every segment's filter subtracts it
  /// from its specific force (AttitudeEstimator::SetLinearAcceleration) until it is changed;
  /// zero = none.
  void SetLinearAcceleration(Vec3 a_W);

  /// The posture at time now_us with the root at p_W_root: every segment at its newest sample.
  PostureOut Posture(int64_t now_us, Vec3 p_W_root) const;
  /// The posture of one instant t (us, on the samples' clock): every segment's orientation
  /// interpolated (slerp) to t between its own samples around it (each filter's output per sample
  /// is kept for the last kHistory samples); a segment whose newest sample is older than t is held
  /// at it and marked late by its age_us. States as at now_us.
  PostureOut PostureAt(int64_t t, int64_t now_us, Vec3 p_W_root) const;
  /// The newest instant every live segment (tracked or initialising at now_us) has reached: the
  /// oldest of their newest sample times (a posture there needs no segment held). -1: none live.
  int64_t CompleteInstant(int64_t now_us) const { return LiveInstant(now_us, true); }
  /// The newest sample time of any live segment (-1: none live).
  int64_t NewestInstant(int64_t now_us) const { return LiveInstant(now_us, false); }
  /// A segment's newest sample time (-1: none) and its segment orientation at it (the sensor's
  /// with the captured offset; the sensor's own before a capture).
  int64_t LastSampleUtime(Segment s) const { return seg_[static_cast<int>(s)].last_utime; }
  std::optional<Quat> SegmentOrientation(Segment s) const;
  /// A segment sensor's linear acceleration at instant t, W (true NED), m/s^2: its specific force
  /// (linear between its samples around t; the newest when t is later) turned into W by the
  /// sensor's orientation at t, plus gravity (0 standing, (0, 0, g) in free fall). NaN when it has
  /// no sample.
  Vec3 AccelerationAt(Segment s, int64_t t) const;
  static constexpr int kHistory = 32;

  const TrackerCounters& counters() const { return counters_; }
  /// A message for this wearer that could not be decoded at all.
  void CountMalformed() { ++counters_.malformed; }
  bool captured() const { return alignment_.captured(); }
  /// Current sensor orientation of a segment (NED), if it has ever reported.
  std::optional<Quat> SensorOrientation(Segment s) const;
  const body::BodyModel& body() const { return body_; }
  /// The last update's AttitudeFlags of a segment's filter (0 if it has none).
  uint32_t FilterFlags(Segment s) const;
  /// A segment filter's gyro bias estimate, sensor frame, rad/s (zero if it has none).
  Vec3 GyroBias(Segment s) const;
  /// A segment's state at time now_us (what Posture reports, without computing the pose).
  SegmentState StateOf(Segment s, int64_t now_us) const;
  /// Samples received per segment since construction.
  int64_t segment_samples(Segment s) const { return seg_[static_cast<int>(s)].samples; }

 private:
  Vec3 lin_acc_filter_{0, 0, 0};  // SetLinearAcceleration's, in the filters' (magnetic) frame
  struct Seg {
    std::unique_ptr<AttitudeEstimator> filter;
    int64_t last_seq = -1;
    int64_t last_utime = -1;
    int64_t first_utime = -1;
    int64_t samples = 0;
    int64_t seen_seq = -1;  // highest in-order seq that arrived (accepted or malformed)
    double dt_avg = 0;      // mean interval between samples, s (restart loss estimate)
    int64_t cand_seq = -1, cand_utime = -1;  // out-of-window samples that may become the new base
    int cand_count = 0;
    double motion = 0;  // peak-held bias-corrected rotation rate, rad/s (decays with tau 0.5 s)
    std::optional<TrackerSnapshot::Bias> restore_bias;  // applied when the filter starts
    // The filter's output (magnetic NED) at its last kHistory samples, a ring.
    Vec3 last_rate{0, 0, 0};  // the newest sample's bias-corrected gyro, sensor frame, rad/s
    std::array<int64_t, kHistory> hist_t{};
    std::array<Quat, kHistory> hist_q{};
    std::array<Vec3, kHistory> hist_f{};  // the sample's specific force, sensor frame, m/s^2
    int hist_n = 0, hist_next = 0;
  };
  /// Where t falls in a segment's history (hist_n > 0): between samples `before` and `after`
  /// (indices into the ring) at weight w of `after`; `newest`: at or after the newest sample
  /// (before = after = it).
  struct Bracket {
    size_t before, after;
    double w;
    bool newest;
  };
  static Bracket HistoryAt(const Seg& g, int64_t t);
  /// The oldest (or newest) of the live segments' newest sample times; -1: none live.
  int64_t LiveInstant(int64_t now_us, bool oldest) const;
  /// Segment g's sensor orientation at t (true NED), *age = t - the time used (0: interpolated).
  std::optional<Quat> SensorAt(const Seg& g, int64_t t, int64_t* age, bool* predicted) const;
  enum class Order { kInWindow, kDuplicate, kRestart, kResync, kReject };
  Order Classify(Seg& g, int64_t seq, int64_t utime);
  std::array<std::optional<Quat>, body::kSegments> Sensors() const;

  body::BodyModel body_;
  TrackerParams params_;
  std::array<Seg, body::kSegments> seg_;
  body::SensorAlignment alignment_;
  TrackerCounters counters_;
};

}  // namespace mocap::fusion
