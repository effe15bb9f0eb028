#pragma once
// One wearer's sensors -> posture (pure: times are passed in, nothing is read from a clock).
// One AttitudeEstimator per segment that reports samples; sample bookkeeping per segment (lost by
// sequence gaps, duplicates, out of order, malformed); stale segments held and flagged; the
// sensor-to-segment alignment and the body model.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>

#include "mocap/fusion/attitude_estimator.h"
#include "mocap/fusion/body_model.h"

namespace mocap::fusion {

struct TrackerParams {
  AttitudeParams attitude;        // per-sensor filter parameters (frame is forced to NED)
  double stale_timeout = 0.25;    // s without a sample before a segment is held and flagged stale
  double settle_time = 1.0;       // s after a segment's first sample before it counts as tracked
  double max_dt = 0.5;            // s; a longer gap restarts the segment's filter
  /// Magnetic declination of the site, rad (east of true north). The filters' north is magnetic
  /// north; their orientations are turned by it about the vertical so that W's x axis is true north.
  double declination = 0;
};

/// One calibrated MARG sample of a segment (SI, sensor frame; mag NaN = none).
struct SegmentSample {
  int64_t utime = 0;  // acquisition time, us
  int64_t seq = 0;
  Vec3 gyro, accel, mag;
  bool gyro_saturated = false;  // marg_sample_t.FLAG_GYRO_SATURATED
};

enum class SampleResult { kAccepted, kDuplicate, kOutOfOrder, kMalformed };

/// Segment states (body_posture_t.SEGMENT_* values).
enum class SegmentState : int8_t { kUntracked = 0, kTracked = 1, kStale = 2, kInitialising = 3 };

struct PostureOut {
  SegmentArray q_WS;  // segment orientations in W (NED)
  Joints joints;      // m, W
  std::array<SegmentState, kSegments> state{};
  std::array<int64_t, kSegments> age_us{};  // now - newest sample of the segment (-1 = never)
  int64_t newest_utime = 0;                 // newest sample used, us
};

struct TrackerCounters {
  int64_t received = 0, lost = 0, duplicate = 0, out_of_order = 0, malformed = 0, restarts = 0;
};

class WearerTracker {
 public:
  WearerTracker(const BodyDimensions& body, const TrackerParams& params = {});

  /// Feeds one sample of segment s. Non-finite gyro/accel is malformed; a repeated sequence
  /// number a duplicate; an older one (or an older time) out of order. Sequence gaps count as lost.
  SampleResult Add(Segment s, const SegmentSample& x);

  /// Eq. 26 for every segment that has a current orientation: the wearer stands in the reference
  /// pose facing heading_rad now. Returns the number of segments captured.
  int CaptureReferencePose(double heading_rad = 0);
  /// Heading alignment: the wearer faces heading_rad now.
  void AlignHeading(double heading_rad);
  /// Restart every segment's filter.
  void ResetFilters();
  /// Velocity aiding: the wearer's low-frequency linear acceleration, W (true NED), m/s^2, e.g.
  /// from its GNSS velocity (positioning::RootAcceleration). Every segment's filter subtracts it
  /// from its specific force (AttitudeEstimator::SetLinearAcceleration) until it is changed;
  /// zero = none.
  void SetLinearAcceleration(Vec3 a_W);

  /// The posture at time now_us with the root at p_W_root.
  PostureOut Posture(int64_t now_us, Vec3 p_W_root) const;

  const TrackerCounters& counters() const { return counters_; }
  /// A message for this wearer that could not be decoded at all.
  void CountMalformed() { ++counters_.malformed; }
  bool captured() const { return alignment_.captured(); }
  /// Current sensor orientation of a segment (NED), if it has ever reported.
  std::optional<Quat> SensorOrientation(Segment s) const;
  const BodyModel& body() const { return body_; }
  /// The last update's AttitudeFlags of a segment's filter (0 if it has none).
  uint32_t FilterFlags(Segment s) const;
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
  };
  std::array<std::optional<Quat>, kSegments> Sensors() const;

  BodyModel body_;
  TrackerParams params_;
  std::array<Seg, kSegments> seg_;
  SensorAlignment alignment_;
  TrackerCounters counters_;
};

}  // namespace mocap::fusion
