#pragma once
// mocap-fusiond's node: LCM in -> WearerTracker per wearer -> LCM out. Reads the clock and does
// LCM, so it lives outside the pure library; tests run it in-process over memq://.
#include "mocap/io/clock.h"
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>

#include "mocap/io/throttled_log.h"
#include "mocap/link/auth.h"
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "mocap/common/clock_offset.h"
#include "mocap/fusion/body_root.h"
#include "mocap/fusion/wearer_tracker.h"
#include "mocap/positioning/root_acceleration.h"
#include "mocap/positioning/root_filter.h"
#include "mocap/io/udpm_receiver.h"

namespace mocap::fusion {

struct FusionConfig {
  std::string lcm_url;               // default $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0
  std::string channel_prefix;        // before "MOCAP/"
  /// The site key's file (link/auth.h): every message published carries a MAC, every message
  /// received must (else dropped and counted). "" = off (the lab).
  std::string auth_key_file;
  std::string node_name = "fusiond";  // MOCAP/NODE/<node_name>, command answers' node
  std::vector<std::string> wearers;  // empty = every wearer seen on the network
  double rate_hz = 100;              // posture rate, 1..1000
  double height = 1.75;              // default standing height of a wearer, m
  std::map<std::string, double> wearer_height;  // wearer.<name>.height
  std::map<std::string, body::Sex> wearer_sex;   // wearer.<name>.sex (the anthropometric table)
  /// Measured dimensions, m: wearer.<name>.length.<segment>, .hip_half_width, .shoulder_half_width,
  /// .foot_drop (override the ratios of the height).
  std::map<std::string, std::map<std::string, double>> wearer_dims;
  /// wearer.<name>.mount.<segment> = w x y z: a known sensor mounting (the sensor in the segment
  /// frame); that segment needs no reference-pose capture.
  std::map<std::string, std::map<Segment, Quat>> wearer_mounts;
  /// wearer.<name>.segments = the segments the wearer wears sensors on: a reference-pose capture
  /// is refused while any of them has no live sensor (it would leave that segment unaligned).
  /// Not set: whatever sensors are live are captured. mocap-launch sets it from the site.
  std::map<std::string, std::vector<Segment>> wearer_segments;
  body::BodyDimensions DimensionsOf(const std::string& wearer) const;
  bool publish_orientations = false;  // also MOCAP/<w>/<seg>/ORIENT (segment_orientation_t) per posture
  bool publish_on_arrival = true;    // publish when all live segments have a new sample (else on the tick)
  /// The instant a posture is of: "complete" = the newest all live segments have reached, each
  /// interpolated to it (exact; waits up to one sample period for unsynchronised sensors) |
  /// "newest" = the newest sample's, the others carried forward with their gyro (lowest latency).
  std::string posture_instant = "complete";
  double predict_max = 0.05;         // s: "newest" carries a segment forward at most this far, else holds it
  double capture_after = -1;         // s after a wearer's first sample: capture the reference pose (-1 = on command only)
  double capture_heading_deg = 0;    // facing direction for that capture, deg from north
  /// The posture the wearer stands in for a capture (capture_posture = neutral | zero | "h k a e").
  body::StandingPosture capture_posture = body::StandingPosture::Neutral();
  double stale_timeout = 0.25;       // s
  double declination_deg = 0;        // site magnetic declination, deg east of true north
  double health_period = 1.0;        // s
  double duration = 0;               // s, 0 = until SIGINT/SIGTERM
  bool fast_receive = true;          // udpm://: receive with recvmmsg (UdpmReceiver), not LCM's path
  bool velocity_aiding = true;       // the wearer's acceleration from its fixes' velocity into the filters
  // Bounds on what a stranger on the network can make the node do.
  int max_wearers = 256;             // wearers tracked at once; a new name beyond it is counted and ignored
  double wearer_timeout = 30;        // s without a sample: a wearer not in `wearers` is forgotten (0 = never)
  double max_commands_per_s = 20;    // commands carried out per second (burst: 2 s worth); more are counted, ignored
  io::UdpmLimits receive;            // receive.max_message_bytes, .max_partial_bytes, .max_partials, .partial_timeout
  AttitudeParams attitude;           // attitude.<param> keys
  // What a restart keeps (the captured alignment, each filter's gyro bias, the counters).
  std::string state_file;            // "" = nothing kept
  double state_period = 5;           // s between saves (also after every capture / alignment, and at the stop)
  double state_max_age = 600;        // s; an older state file is not restored (the sensors may have moved)
  double capture_max_rate_deg = 20;  // a capture is refused while a segment turns faster (deg/s)
  /// Where the root comes from: "body" = the legs' kinematics with foot contact (BodyRoot), the
  /// fixes correcting its drift slowly, when both legs (thighs, shanks, feet) are tracked, else the
  /// fixes | "fixes" = the smoothed fixes alone (the root filter).
  std::string root_source = "body";
  /// Functional calibration after a capture: "knees", "elbows", "knees elbows" or "" (none): each
  /// hinge's axis identified from its two sensors' rates over functional_calibration_seconds of
  /// motion, the segments' lateral axes turned onto it (body/hinge_axis.h).
  std::vector<std::string> functional_calibration;
  double functional_calibration_seconds = 8;
  BodyRootParams body_root;          // root.* keys (root.ground = a height, m, or "fixes")

  void Set(const std::string& key, const std::string& value, const std::string& where);
  void Validate() const;
  std::string Dump() const;
  static std::string KeysHelp();
};

/// The node's clocks: real by default; mocap-replay drives a virtual one from the log's times so
/// that the same log gives the same postures, bit for bit.
class NodeClock {
 public:
  virtual ~NodeClock() = default;
  virtual int64_t Wall() const { return io::NowUtime(); }       // us since the Unix epoch
  virtual int64_t Mono() const { return io::MonotonicUs(); }    // us, monotonic
};

class FusionNode {
 public:
  /// external: an LCM instance to use instead of opening cfg.lcm_url (tests share a memq://).
  /// clock: nullptr = the real clocks.
  explicit FusionNode(const FusionConfig& cfg, lcm::LCM* external = nullptr, const NodeClock* clock = nullptr);
  /// Publishes the postures and health due by the clock's time, without waiting or handling
  /// messages (offline drivers call it between the messages they deliver).
  void Advance();
  /// Offline drivers: hands the node one message as LCM would have delivered it on `channel`
  /// (MARG, FIX and CMD channels are handled, any other is ignored). Same checks as live.
  void Deliver(const std::string& channel, const void* data, int size);
  /// Where the node's messages go: LCM (default, an empty sink) or this function (offline
  /// drivers), called with the channel and the encoded message.
  using Sink = std::function<void(const std::string& channel, const void* data, int size)>;
  void SetSink(Sink sink) { sink_ = std::move(sink); }
  /// The final health report (Run does it on exit).
  void Finish() { PublishHealth(WallUtime()); }
  /// Runs until `stop` is set or the configured duration has passed. Returns 0.
  int Run(const std::atomic<bool>& stop);
  /// Handles messages and publishes on schedule for `seconds` (wall clock).
  void Spin(double seconds);
  /// Totals over all wearers (for the final log line and tests).
  struct Totals {
    int64_t received = 0, lost = 0, duplicate = 0, out_of_order = 0, malformed = 0, postures = 0, fixes = 0,
            fixes_rejected = 0;
    int64_t clock_resyncs = 0;  // times a wearer's samples were found > 2 s off the host clock (or back)
    int64_t seq_resyncs = 0, sensor_restarts = 0;
    int64_t wearers = 0, wearers_refused = 0, wearers_expired = 0;
    int64_t fixes_mismatched = 0;     // FIX whose wearer is not its channel's
    int64_t commands = 0, commands_rate_limited = 0;
    io::UdpmCounters receiver;        // the fast receive path's (zero without it)
    /// Newest sample's acquisition -> publish, whole run, over postures with a sample not
    /// published before.
    double latency_p50_ms = NAN, latency_p99_ms = NAN;
  };
  Totals totals() const;
  /// Writes the state file now (atomically: a temporary file renamed). False, and `why`, on failure.
  bool SaveState(std::string* why);
  /// Wearers restored from the state file at start (when they first appeared), captures refused.
  int64_t wearers_restored() const { return wearers_restored_; }
  int64_t captures_refused() const { return captures_refused_; }

 private:
  struct Wearer {
    std::string name;
    std::unique_ptr<WearerTracker> tracker;
    int64_t first_utime = -1;
    int64_t first_mono = -1;
    int64_t last_sample_mono = -1;  // last accepted sample (expiry)
    bool configured = false;        // named in cfg.wearers: never expires
    bool auto_captured = false;
    bool capture_waiting = false;   // capture_after came while the wearer moved (counted once)
    int64_t seq = 0;
    int64_t postures_in_period = 0;
    std::vector<float> latency_ms;
    std::array<int64_t, body::kSegments> samples_at_last_health{};
    int64_t last_instant = -1;  // the instant (sample time) of the last posture published
    std::array<int64_t, body::kSegments> samples_at_last_posture{};
    std::array<std::string, body::kSegments> sensor_ids;  // of the last accepted sample per segment
    int64_t last_publish_mono = 0;
    int64_t last_arrival_mono = 0;  // last posture published on arrival
    int64_t last_latency_utime = 0;  // newest sample time of the last posture whose latency counted
    ClockOffset clock;  // host clock - the samples' clock (0 unless they are > 2 s apart)
    positioning::RootFilter root;
    positioning::RootAcceleration root_acc;
    bool have_fix = false;
    int64_t fixes = 0, fixes_rejected = 0;
    std::unique_ptr<BodyRoot> body_root;  // root_source = body
    // Functional calibration: per hinge the parent's and child's rates since the capture.
    std::vector<std::array<std::vector<Vec3>, 2>> hinge_g;
    bool hinges_done = false;
    int64_t last_hinge_instant = -1;  // the last posture instant whose rates were kept
    bool body_root_live = false;          // the last posture's root came from it
    int64_t root_replacements = 0;        // BodyRoot's, as last logged
  };
  void OnLcm(const lcm::ReceiveBuffer* rb, const std::string& channel);
  void OnMarg(const lcm::ReceiveBuffer* rb, const std::string& channel);
  void OnCommand(const lcm::ReceiveBuffer* rb, const std::string& channel);
  void OnFix(const lcm::ReceiveBuffer* rb, const std::string& channel);
  Vec3 RootOf(Wearer& w, int64_t now, double sigma[3], int8_t* state);
  Wearer* Find(const std::string& name, bool create);
  void PublishPostures(int64_t now_utime);
  void PublishPosture(Wearer& w, int64_t now_utime, bool on_arrival);
  void PublishOrientations(const Wearer& w, const PostureOut& p);
  /// Functional calibration: collects the hinges' rates, aligns them once there is enough.
  void CollectHinges(Wearer& w, const PostureOut& p);
  std::vector<std::pair<Segment, Segment>> hinges_;  // (parent, child) of each hinge calibrated
  /// The reference capture (command or capture_after): the alignment, and what depends on it.
  int Capture(Wearer& w, double heading_rad);
  int64_t hinge_calibrations_ = 0;
  /// Every live segment has a sample newer than the last posture.
  bool FreshSet(const Wearer& w, int64_t now_utime) const;
  void PublishHealth(int64_t now_utime);
  void PublishNodeStatus(int64_t now_utime);
  void ExpireWearers();
  bool HasLiveSegment(const Wearer& w, int64_t now_utime) const;
  /// The segments of wearer.<name>.segments without a live sensor, comma-separated ("" = none).
  std::string SilentSegments(const std::string& name, const Wearer& w) const;
  bool TakeCommandToken();
  /// Now on the wearer's samples' clock.
  int64_t SampleClock(const Wearer& w) const { return WallUtime() - w.clock.offset(); }
  int64_t clock_resyncs_ = 0;
  template <typename Msg>
  void Publish(const std::string& channel, const Msg& m);

  FusionConfig cfg_;
  Sink sink_;
  link::MessageAuth auth_;
  io::ThrottledLog log_{"mocap-fusiond"};
  std::string sign_buf_;
  std::unique_ptr<io::UdpmReceiver> receiver_;  // the fast receive path (udpm:// and fast_receive)
  std::vector<uint8_t> encode_buf_;
  std::unique_ptr<lcm::LCM> own_lcm_;
  lcm::LCM& lcm_;
  int64_t next_tick_ = 0, next_health_ = 0;
  std::map<std::string, Wearer> wearers_;
  int64_t malformed_unknown_ = 0;  // undecodable messages on channels of no known wearer
  int64_t wearers_refused_ = 0, wearers_expired_ = 0, fixes_mismatched_ = 0, commands_ = 0,
          commands_rate_limited_ = 0;
  TrackerCounters retired_;  // of expired wearers, kept in the totals
  int64_t retired_fixes_ = 0, retired_fixes_rejected_ = 0;
  int64_t last_expire_mono_ = -1;  // ExpireWearers from Find: at most every 100 ms
  double command_tokens_ = -1;     // token bucket (-1 = full at the first command)
  int64_t command_tokens_mono_ = 0;
  std::vector<int64_t> latency_hist_ = std::vector<int64_t>(5001, 0);  // 10 us bins to 50 ms, then overflow
  int64_t postures_ = 0;
  void LoadState();
  std::map<std::string, TrackerSnapshot> restore_;  // from the state file, until the wearer appears
  int64_t wearers_restored_ = 0, captures_refused_ = 0, state_saves_ = 0, state_save_errors_ = 0;
  int64_t next_state_ = 0;
  std::string state_error_;
  NodeClock real_clock_;
  const NodeClock* clock_;
  const std::string mocap_prefix_;     // channel_prefix + "MOCAP/"
  const std::string command_channel_;  // channels::Command(channel_prefix)
  int64_t WallUtime() const { return clock_->Wall(); }
  int64_t MonoUtime() const { return clock_->Mono(); }
};

}  // namespace mocap::fusion
