#pragma once
// The root from the body (pure: times are passed in): foot contact, feet that stand still on the
// ground, and a root that moves with the legs' kinematics between position fixes.
//
// Each posture instant gives the body's joints relative to the root (forward kinematics with the
// root at the origin) and, when the pelvis has a sensor, its measured acceleration. Four contact
// points are followed: each foot's heel (below the ankle on the sole) and toe (the foot's
// outboard end).
//   - The root's velocity is predicted from its velocity and the trunk's acceleration (inertia:
//     the relative motion of two feet tells nothing about which of them stands, the trunk does).
//     A point's speed over the ground u is its motion relative to the root (backward difference
//     over `velocity_window`) plus that prediction.
//   - A contact begins when u < `contact_speed` and the point is below `contact_height` above
//     the ground (or is the lowest point), and ends when u > `release_speed` (hysteresis). All
//     contacts end while the trunk falls freely (a running wearer's flight: the pelvis sensor's
//     specific force below `flight_force` x g, until above `landing_force` x g). Not in flight
//     and nothing in contact, the slowest point that is slow enough stands.
//   - A point in contact keeps the place where its contact began (its anchor). Its weight follows
//     its stillness (1 below `still_speed`, 0 at `release_speed`) and rises or falls over
//     `ramp_time` (the anchor slipping with the point as it falls), so the root never steps; a
//     point rising over the ground loses its weight between `rise_speed` / 2 and `rise_speed`
//     (a toe at push-off leaves the ground well before it is faster than `release_speed`). The
//     root is the mean of anchor - (the point relative to the root), weighted by weight^4: a stance
//     foot does not move, the root moves stance to stance with the legs, and with no point in
//     contact it flies (the prediction). The root's velocity is the prediction corrected towards
//     the kinematics' over 0.1 s (its vertical part over 0.3 s: the trunk's accelerometer, not a
//     leg's orientation errors times its rotation, carries a runner into the flight).
//   - An anchor's height relaxes to the ground (time constant `ground_time_constant`): the stance
//     feet stand on it and the pelvis height follows from the legs.
//
// Horizontal drift (heading and length errors accumulate with distance) is pulled out towards a
// position source's estimate of the root (the root filter's smoothed GNSS/UWB root, given each
// posture or at the fix rate) at the rate error / `fix_time_constant` (an error beyond twice the
// estimate's sigma faster, by the square of how far beyond, up to 20x: the body was moved another
// way), the rate itself changing smoothly (over 1 s): never a step. The correction is paid where
// no standing foot shows it: in a flight, or shared by both feet in double support (the step
// lands a little longer or shorter); on one foot it is owed until then (standing on both feet it
// is paid as it comes). An error beyond 1 m and 4 sigma for 2 s is not drift: the wearer is placed
// again there (a step; `replacements` counts them). The first estimate places the wearer (before
// it the root stands over the site origin and `known` is false). The ground's height is fixed (`ground_z`:
// the site frame's ground, default 0) or the fixes' (`ground_from_fixes`: their vertical averaged
// over `ground_fix_time_constant`).
//
// Measured on simulated walks and runs through the real per-sensor filters
// (tests/fusion/body_root_test.cc): contact onsets and ends within 2 samples of the simulator's;
// stance feet within 0.7 / 1.3 cm of the truth (p95, walk / run), skating 1.4 / 0.03 cm/s, root
// jitter p99 0.52 / 0.74 cm, vertical root RMS 0.3 / 0.6 cm. A new ground from the fixes moves
// the root and the anchors with it (a change of frame, not motion: it does not enter the
// velocity).
//
// Method: a stance-anchored kinematic root as inertial motion-capture suits use (Roetenberg,
// Luinge, Slycke, "Xsens MVN: full 6DOF human motion tracking using miniature inertial sensors",
// Xsens Technologies, 2009: contact points of the feet, the body's kinematics between them); the
// zero-velocity test is that of Skog, Handel, Nilsson, Rantakokko, "Zero-velocity detection - an
// algorithm evaluation", IEEE Trans. Biomed. Eng. 57(11), 2010, applied to points of the
// kinematic chain instead of a foot sensor alone.
#include <array>
#include <cstdint>

#include "mocap/common/quat.h"
#include "mocap/body/body_model.h"

namespace mocap::fusion {

struct BodyRootParams {
  double contact_speed = 0.5;        // m/s: a point slower than this over the ground begins a contact
  double release_speed = 0.8;        // m/s: and ends faster than this
  double still_speed = 0.2;          // m/s: a point in contact has its full weight below this
  double rise_speed = 0.2;           // m/s: ... and none while it rises faster than this (full below half; 0 = off)
  double contact_height = 0.05;      // m above the ground: a contact begins below this (or at the lowest point)
  double ramp_time = 0.03;           // s: a point's weight rises (falls) over this as its contact begins (ends)
  double velocity_window = 0.01;     // s: span of the backward difference of a point's motion
  double flight_force = 0.35;        // x g: the trunk's specific force below this = flight
  double landing_force = 0.6;        // x g: and back in contact above this
  double ground_time_constant = 0.04;  // s: a stance point's height relaxes to the ground
  double fix_time_constant = 8;       // s: horizontal drift corrected towards the position estimate
                                       // (faster for an error beyond 2 sigma of the estimate)
  double ground_fix_time_constant = 60;  // s: ground from the fixes (ground_from_fixes)
  bool ground_from_fixes = false;    // the ground's height from the fixes, else `ground_z`
  double ground_z = 0;               // the ground's z in W (NED: down), m
  /// Throws std::invalid_argument naming the first bad field.
  void Validate() const;
};

class BodyRoot {
 public:
  explicit BodyRoot(const body::BodyModel& body, const BodyRootParams& p = {});

  struct Out {
    Vec3 p_W_root;                            // W, m
    std::array<double, body::kContactPoints> weight{};  // weight of each point in the root
    std::array<bool, body::kContactPoints> contact{};   // each point in contact
    std::array<double, body::kContactPoints> speed{};   // each point's speed over the ground (u), m/s
    std::array<double, body::kContactPoints> height{};  // each point's height above the ground, m
    bool left_contact = false, right_contact = false;  // the foot's heel or toe in contact
    bool flight = false;                      // the trunk in free fall
    bool known = false;                       // placed by a position estimate (else at the site origin)
    double ground_z = 0;                      // the ground used, W z, m
    int64_t replacements = 0;                 // times placed again (an error beyond 1 m and 4 sigma for 2 s)
  };
  /// One posture instant t_us (increasing; a repeat returns the last result): the segment
  /// orientations and the joints with the root at the origin; `a_pelvis` the trunk sensor's linear
  /// acceleration in W (m/s^2, WearerTracker::AccelerationAt; NaN = no trunk sensor: a constant
  /// velocity is predicted and flight is not detected); `target` the position source's root at t
  /// (NaN = none now) and `target_sigma` its horizontal 1-sigma (m; NaN = 1 m).
  Out Update(int64_t t_us, const body::SegmentArray& q_WS, const body::Joints& rel, Vec3 a_pelvis, Vec3 target,
             double target_sigma = NAN);
  /// A fix's root height (W z, m) at t_us, for the ground from the fixes (ignored otherwise): the
  /// ground is where the fix's root would stand on the legs as they are, averaged (1/n, then
  /// exponentially over ground_fix_time_constant).
  void AddGroundFix(int64_t t_us, double fix_root_z);
  const Out& last() const { return out_; }
  /// After a gap: the contacts and velocities start again, the root keeps its place.
  void Reset();
  /// Everything, the place too: the next position estimate places the wearer again.
  void Forget();

 private:
  const body::BodyModel& body_;
  BodyRootParams p_;
  // Points relative to the root over the last velocity_window (a short ring).
  static constexpr int kRing = 16;
  std::array<int64_t, kRing> ring_t_{};
  std::array<std::array<Vec3, body::kContactPoints>, kRing> ring_r_{};
  int ring_n_ = 0, ring_next_ = 0;
  std::array<Vec3, body::kContactPoints> anchor_{};
  std::array<double, body::kContactPoints> w_{};
  std::array<bool, body::kContactPoints> contact_{};
  Vec3 root_{0, 0, 0}, v_{0, 0, 0};
  int64_t t_ = -1;
  Vec3 pull_{0, 0, 0}, pull_target_{0, 0, 0};  // the drift correction's rate, m/s (and what the last estimate asks)
  Vec3 owed_{0, 0, 0};  // correction owed, not yet paid (single support), m
  Vec3 pay_v_{0, 0, 0};  // the speed it is being paid at, m/s
  int64_t far_since_ = -1;  // since when the estimate has been beyond kReplaceDistance
  bool started_ = false, flight_ = false;
  double airborne_ = 0;  // s with no point in contact
  Out out_;
  double ground_z_ = 0;
  double ground_applied_ = 0;  // the ground the root and anchors stand on (a new one moves them with it)
  int64_t ground_fixes_ = 0, ground_fix_t_ = -1;  // ground from the fixes: how many, the last's time
};

}  // namespace mocap::fusion
