#pragma once
// A whole simulated wearer (pure): a person who stands in the reference pose, then walks or runs
// through a site on a straight line or a circle, for as long as asked, with the motion of a real
// CMU capture. It is the one source of truth that the simulated sensors (mocap-sensord), the
// simulated positioning receiver (mocap-positiond) and the demo's scoring share: each process
// builds it from the same script and clip and gets the same motion.
//
// Timeline (t in s from the script's epoch):
//   [0, stand)                      standing (script.standing: by default the neutral posture that
//                                   mocap-fusiond's capture assumes), facing `heading`
//   [stand, stand + transition)     moving into the gait: limbs swing from the reference pose to the
//                                   gait's first frame, the speed rises from 0 (raised cosine)
//   [stand + transition, ...)       the gait: one cycle cut from the clip (FindGaitCycle), repeated,
//                                   steered along the path; exactly periodic (the small mismatch
//                                   between the cycle's ends is spread linearly over the cycle)
// After `gait_s` of gait the motion plays backwards (sensor::BvhMotion), so make gait_s long enough.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mocap/common/quat.h"
#include "mocap/common/segments.h"
#include "mocap/body/body_model.h"
#include "mocap/sensor/bvh.h"
#include "mocap/sensor/motion.h"

namespace mocap::simulation {

/// Our body model fitted to a CMU skeleton (at one frame of a clip).
struct CmuFit {
  body::BodyDimensions dims;               // lengths measured from the skeleton
  std::array<int, kNumSegments> joint{};     // the BVH joint of each segment
  std::array<int, kNumSegments> outboard{};  // the joint at its outboard end
  /// Segment frame -> joint frame: q_segment = q_WJ * A; the reference pose is q_WJ = A^-1.
  std::array<Quat, kNumSegments> A{};
  std::array<Vec3, kNumSegments> mid_J{};    // the segment's midpoint in its joint frame, m
};
/// Throws std::runtime_error when the clip lacks a CMU joint.
CmuFit FitCmuSkeleton(const sensor::BvhClip& clip, int frame = 1);

/// The clip's person's stature, m: frame 0 (a CMU clip's T-pose), the head's end over the lower
/// toe. Throws std::runtime_error when the clip lacks those joints.
double ClipStature(const sensor::BvhClip& clip);

/// How high above the clip's floor its feet stand, m: the body model's contact points
/// (body::ContactPoints: heel and toe) posed from frames [first, end), the 30th percentile of the
/// lowest point's height (a run's flight frames lie above it). A CMU clip's toe joints sit inside
/// the shoe, 2-5 cm up.
double ClipStanceHeight(const sensor::BvhClip& clip, const CmuFit& fit, int first, int end);

/// How far the clip's standing foot slides and how high it stands over frames [first, first +
/// frames]: element k's N and E are the horizontal displacement, m, of the ground contact
/// accumulated from `first` to `first + k` (element 0's are zero), its D minus the contact's
/// height above the floor at `floor_height` (ClipStanceHeight). Each frame's contact is the body
/// model's contact points (heel, toe) within 2 cm of the floor and slower than 0.5 m/s, weighted towards the lowest and
/// the slowest; a frame with none on the ground (a run's flight) adds no slide and takes the
/// height between the contacts around it. Recorded stance feet slide a few percent of the
/// distance travelled and sink into the floor and rise from it by a centimetre or two (marker
/// and retargeting error: the CMU walk slides 5 %, the run 3 %); a real standing foot does
/// neither, so the simulator takes both out of the root's path.
std::vector<Vec3> ClipStanceSlide(const sensor::BvhClip& clip, const CmuFit& fit, int first, int frames, double floor_height);

/// A gait cycle: frames [first, first + frames) of a clip, chosen where the pose and the joint
/// rates at both ends match best (mean over the rotation channels).
struct GaitCycle {
  int first = 0, frames = 0;
  double mismatch_deg = 0;  // mean angular mismatch of the joints between the ends, deg
};
/// Throws std::invalid_argument when the clip is shorter than min_s + 2 frames.
GaitCycle FindGaitCycle(const sensor::BvhClip& clip, double min_s, double max_s);

/// The move from standing into the gait, as every part of a simulated wearer makes it: for the
/// first 70 % of `transition` s the pose turns in place from the standing one into the gait's
/// first frame (a raised cosine: no rate at either end); in the last 30 % the gait plays from its
/// start with its speed rising from 0 to 1 (a raised cosine: a brisk start, as people start, not
/// seconds of slow motion), so that every point moves as the gait moves it (the standing feet
/// stand, the hips go over them) and nothing jumps; from `stand + transition` the gait plays at
/// its own speed, `0.15 transition` s into it.
struct TransitionClock {
  double stand = 0, transition = 0;
  double turn_end() const { return stand + 0.3 * transition; }  // the gait's speed-up begins
  double gait_start() const { return stand + transition; }      // at full speed
  double gait_lead() const { return 0.5 * (gait_start() - turn_end()); }  // gait time at gait_start(), s
  /// The turn's progress (0 standing .. 1 the gait's first pose) at t, and its rate, 1/s.
  double Turn(double t, double* rate = nullptr) const;
  /// Gait time at t >= turn_end(), s; its rate (0..1) and the rate's derivative, 1/s.
  double GaitTime(double t, double* rate = nullptr, double* rate_dot = nullptr) const;
};

/// A joint frame (and a point on it) through a wearer's timeline (TransitionClock): `stand` s in
/// the reference pose q_ref, where the gait's first frame puts it; the turn into the gait's
/// first frame in place; the gait speeding up from rest; the gait.
class WornJoint final : public sensor::Motion {
 public:
  WornJoint(sensor::BvhMotion gait, const Quat& q_ref, double stand, double transition);
  sensor::MotionState At(double t) const override;
  double duration() const override { return clock_.gait_start() + gait_.duration() - clock_.gait_lead(); }

 private:
  sensor::BvhMotion gait_;
  Quat ref_;
  TransitionClock clock_;
  Vec3 r_;
};

/// A sensor mounted on a moving frame: q_WS = q_WF * mount (rates in the sensor frame).
class MountedMotion final : public sensor::Motion {
 public:
  MountedMotion(std::unique_ptr<sensor::Motion> frame, const Quat& mount) : frame_(std::move(frame)), mount_(mount) {}
  sensor::MotionState At(double t) const override;
  double duration() const override { return frame_->duration(); }
  const sensor::Motion& frame() const { return *frame_; }

 private:
  std::unique_ptr<sensor::Motion> frame_;
  Quat mount_;
};

struct WearerScript {
  Vec3 start_W;               // where the wearer stands: the ground below the hips, NED site frame, m
  double heading = 0;         // facing direction at the start (and of the path), rad from north
  double turn_radius = 0;     // path curvature: > 0 turns right (clockwise seen from above), < 0 left, 0 straight, m
  double stand_s = 5;         // s standing
  body::StandingPosture standing = body::StandingPosture::Neutral();  // the posture stood in
  double transition_s = 2;    // s moving into the gait
  double gait_s = 120;        // s of gait synthesised
  /// Throws std::invalid_argument naming the field as its sim.* key (start, ..., gait_seconds).
  void Validate() const;
};

class SimulatedWearer {
 public:
  /// `clip`: a CMU-skeleton clip of walking or running; the cycle is searched with a length in
  /// [cycle_min_s, cycle_max_s] (two steps: walking ~1.0-1.4 s, running ~0.6-0.9 s).
  SimulatedWearer(const sensor::BvhClip& clip, const WearerScript& script, double cycle_min_s, double cycle_max_s);

  const WearerScript& script() const { return script_; }
  const CmuFit& fit() const { return fit_; }
  const GaitCycle& cycle() const { return cycle_; }
  const sensor::BvhClip& gait() const { return gait_; }  // the synthesised, steered gait (frame 0 = its start)
  double gait_start() const { return script_.stand_s + script_.transition_s; }
  double speed() const { return speed_; }  // mean speed of the gait, m/s
  /// The clip's person's stature, m: its skeleton upright in its rest (T-)pose, frame 0 of a CMU
  /// clip: the head's end over the lower toe (the truth for a body's proportions).
  double clip_stature() const { return clip_stature_; }

  /// Motion of a joint's frame and of a point on it (joint frame, m) over the whole timeline.
  std::unique_ptr<sensor::Motion> JointMotion(int joint, Vec3 point_J) const;
  /// Motion of a sensor at the middle of segment s, mounted with `mount` (sensor frame in the
  /// segment frame) -- what a simulator turns into readings.
  std::unique_ptr<sensor::Motion> SensorMotion(Segment s, const Quat& mount) const;
  /// The true orientation of segment s at t (the reference pose facing north is identity), NED.
  Quat SegmentTruth(Segment s, double t) const;
  /// All segments at t; faster than 15 calls (one forward-kinematics pass).
  body::SegmentArray Truth(double t) const;
  /// The root (the hips) at t, NED site frame, m, and its velocity. The ground is start_W's z: the
  /// body model's soles (body::ContactPoints) stand on it in the reference pose, and in the gait
  /// its standing contact points do (ClipStanceHeight, ClipStanceSlide: they neither slide nor
  /// sink); standing, the hips are over start_W; in the turn (TransitionClock) they settle where
  /// the gait's first frame has them, then go with the gait.
  Vec3 Root(double t) const;
  Vec3 RootVelocity(double t) const;

 private:
  Quat ReferenceJoint(int segment) const;
  int GaitFrame(double t, double* w) const;  // gait frame f and weight w of f + 1 at t (t >= clock_.turn_end())
  Vec3 PathPoint(double s, double lateral) const;
  double PathHeading(double s) const;

  WearerScript script_;
  TransitionClock clock_;
  CmuFit fit_;
  GaitCycle cycle_;
  sensor::BvhClip gait_;
  double speed_ = 0;
  double clip_stature_ = 0;
  Vec3 root0_;  // the hips at the gait's first frame, m
  double stand_root_z_ = 0;  // the hips standing (the soles on the ground), m
  body::SegmentArray standing_;  // the standing posture's segment orientations, facing north
};

}  // namespace mocap::simulation

namespace mocap::simulation {

/// The `sim.*` keys that describe a simulated wearer, shared by mocap-sensord (sim.motion =
/// wearer) and mocap-positiond (sim.path = wearer): every process of one wearer is given the same
/// values and so simulates the same person.
struct WearerSimSpec {
  std::string gait = "walk";  // walk | run (the bundled CMU clips) | a CMU-skeleton BVH file of a walk or run
  WearerScript script;
  int64_t epoch_utime = 0;    // t = 0 of the script, us since the Unix epoch; 0 = the process's start

  /// Sets one key given without the "sim." prefix; returns false when it is not one of these.
  /// Throws std::invalid_argument naming `what` on a bad value.
  bool Set(const std::string& key, const std::string& value, const std::string& what);
  /// Throws std::invalid_argument naming the sim.* key.
  void Validate() const;
  /// "sim.<key> = value" lines.
  std::string Dump() const;
  /// "  sim.<key>  description" lines for --help.
  static std::string KeysHelp();
  /// The clip file (the bundled clips live in `data_dir`/bvh).
  std::string ClipFile(const std::string& data_dir) const;
  /// Cycle length range searched for this gait, s.
  double CycleMin() const { return gait == "run" ? 0.55 : gait == "walk" ? 0.9 : 0.5; }
  double CycleMax() const { return gait == "run" ? 0.9 : gait == "walk" ? 1.4 : 1.6; }
};

}  // namespace mocap::simulation
