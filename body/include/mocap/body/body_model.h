#pragma once
// The paper's articulated body model (pure): 15 segments, each a quaternion/vector pair.
//
// Every segment has a frame at its inboard (proximal) end, z down. In the reference pose (standing
// upright, arms hanging, facing north) every segment frame is aligned with the earth frame W (NED:
// x north = forward, y east = the wearer's right, z down). A vertex v given in its segment's frame
// is placed in W by the segment's orientation and its inboard-end position:
//     p_W(v) = p_W(inboard) + q_WS v q_WS*,    q_WS = q_sensor * q_offset      (Eq. 24-25)
// so with a sensor on the segment, q_sensor * (q_offset v q_offset*) * q_sensor*. Inboard ends are
// chained from the root: p_W(inboard of s) = p_W(inboard of parent) + q_W,parent a_s, with a_s the
// attachment point of s in its parent's frame. The root is the pelvis, its inboard end the midpoint
// between the hip joints.
//
// Sensor-to-segment alignment (Eq. 26): while the wearer stands in the reference pose,
// q_sensor q_offset = 1, so q_offset = q_sensor^-1. With a heading alignment the wearer may face any
// direction psi while capturing: the reference segment orientation is then Rz(psi) (rotation about
// the down axis) for every segment, so q_offset = q_sensor^-1 Rz(psi), and all segments share that
// forward direction.
//
// Untracked segments (no sensor) keep their parent's orientation; an untracked pelvis takes the
// chest's, and with neither it keeps the reference heading.
#include <array>
#include <optional>
#include <string>

#include "mocap/common/quat.h"
#include "mocap/common/segments.h"
#include "mocap/common/units.h"

namespace mocap::body {

inline constexpr int kSegments = kNumSegments;
using SegmentArray = std::array<Quat, kSegments>;

/// A wearer's sex, for the anthropometric tables that differ by it (de Leva 1996).
enum class Sex { kUnspecified, kFemale, kMale };
std::optional<Sex> SexFromName(const std::string& name);  // "female" | "male" | "unspecified"
const char* SexName(Sex s);

/// Lengths of a wearer's body, m. Segment "length" is its inboard-to-outboard distance.
struct BodyDimensions {
  std::array<double, kSegments> length{};  // indexed by Segment
  double hip_half_width = 0;       // lateral distance of each hip joint from the root, m
  /// How far below the root (along the pelvis's down axis) the hip joints are, m: 0 for the root
  /// between the hip joints (FromHeight); a skeleton whose root sits above the hips (the CMU clips'
  /// Hips joint, 10 cm above them) keeps that drop instead of losing it from the stature.
  double hip_drop = 0;
  double shoulder_half_width = 0;  // lateral distance of each shoulder joint from the spine, m
  double foot_drop = 0;            // ankle height above the sole, m (the foot points forward and down)
  double height = 0;               // standing height, m (informational when measured)

  /// Standard anthropometric ratios of standing height (Winter, "Biomechanics and Motor Control
  /// of Human Movement", segment lengths as fractions of H): thigh 0.245 H, shank 0.246 H, ankle
  /// height 0.039 H, foot 0.152 H, upper arm 0.186 H, forearm 0.146 H, hand 0.108 H, hip-to-shoulder
  /// 0.288 H (pelvis 0.072 H, chest 0.216 H), neck base to head top 0.182 H, shoulder width 0.259 H,
  /// hip joint spacing 0.11 H. Throws std::invalid_argument unless 0.5 m <= height <= 2.5 m.
  static BodyDimensions FromHeight(double height_m);
  /// From stature and sex. kUnspecified: FromHeight (Winter, unisex). kFemale / kMale: de Leva,
  /// "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29(9):1223-1230,
  /// 1996, Table 4 (segment lengths between joint centres of the Zatsiorsky-Seluyanov sample; mean
  /// stature 1.735 m female, 1.741 m male), scaled by stature: thigh HJC-KJC 368.5 / 422.2 mm
  /// (female / male), shank KJC-LMAL 432.3 / 434.0, foot HEEL-TTIP 228.3 / 258.1, upper arm
  /// SJC-EJC 275.1 / 281.7, forearm EJC-WJC 264.3 / 268.9, hand WJC-DAC3 170.1 / 187.9 (to the
  /// fingertip), pelvis = lower trunk OMPH-MIDH 181.5 / 145.7, chest = the rest of CERV-MIDH
  /// (614.8 / 603.3), head VERT-CERV 243.7 / 242.9. The vertical chain (ankle height, shank,
  /// thigh, pelvis, chest, head) is then scaled to sum to the stature exactly (the table's
  /// segments, laid end to end, are 0.4 % shorter (female) and 1.7 % longer (male) than its
  /// stature: the spine's curves); the ankle height and the widths are Winter's (unisex).
  /// `sex` is kept in the result.
  static BodyDimensions FromStature(double height_m, Sex sex);
  Sex sex = Sex::kUnspecified;     // for the segment masses (SegmentInertia)
  double mass_kg = 0;              // body mass, kg (0 = unknown): SegmentMass
  /// Throws std::invalid_argument naming the first non-positive length.
  void Validate() const;
};

/// A segment's share of the body's mass and where its centre of mass is: de Leva (1996) Table 4
/// (female / male; kUnspecified: their mean), the centre of mass as a fraction of the way from the
/// segment's inboard end to its outboard end: head from the neck base (VERT-CERV), pelvis from the
/// hips (the lower trunk OMPH-MIDH), chest from the lumbar joint (the upper and middle trunk
/// combined), the limbs from their proximal joint (hand WJC-DAC3; foot: the heel-to-toe figure
/// applied from the ankle, an approximation). Fractions of one segment (one thigh); the 15 sum to 1.
struct SegmentInertia {
  double mass_fraction;
  double com_fraction;
};
SegmentInertia InertiaOf(Segment s, Sex sex);

struct Joints {
  std::array<Vec3, kSegments> inboard;   // p_W of each segment's inboard end, m
  std::array<Vec3, kSegments> outboard;  // p_W of each segment's outboard end, m
};

class BodyModel {
 public:
  explicit BodyModel(const BodyDimensions& dims);

  static std::optional<Segment> Parent(Segment s);
  /// Attachment point of s in its parent's frame (from the parent's inboard end), m.
  Vec3 Attachment(Segment s) const { return attach_[Index(s)]; }
  /// Outboard end of s in its own frame (from its inboard end), m.
  Vec3 Bone(Segment s) const { return bone_[Index(s)]; }
  const BodyDimensions& dims() const { return dims_; }

  /// Forward kinematics: segment orientations in W and the root position -> every joint, m.
  Joints Forward(const SegmentArray& q_WS, Vec3 p_W_root) const;
  /// The whole body's centre of mass, W, m: the segments' centres (InertiaOf, dims().sex) weighted
  /// by their masses. Standing upright it is 0.55-0.57 of the stature above the soles.
  Vec3 CenterOfMass(const Joints& joints) const;
  /// Eq. 25: vertex v (segment frame, from the inboard end) of segment s in W.
  Vec3 Vertex(Segment s, const Quat& q_sensor, const Quat& q_offset, Vec3 v, const Joints& joints) const;

 private:
  static int Index(Segment s) { return static_cast<int>(s); }
  BodyDimensions dims_;
  std::array<Vec3, kSegments> attach_, bone_;
};

/// The joint angles of a standing posture, deg, with the clinical signs of joint_angles.h (flexion
/// +, ankle dorsiflexion +): pelvis, trunk and head upright, the arms hanging, facing north.
struct StandingPosture {
  double hip_flexion = 0, knee_flexion = 0, ankle_dorsiflexion = 0, elbow_flexion = 0;
  double knee_rotation = 0;  // internal rotation of the shanks (and feet) against the thighs, deg
  /// How people stand (the reference capture's default): hips 3 deg and knees 5 deg flexed, the
  /// feet flat on the ground (so the ankles dorsiflexed by knee - hip = 2 deg), the elbows 10 deg
  /// flexed (arms hanging relaxed). Quiet standing is a few degrees of hip and knee flexion, never
  /// the locked straight limbs of the paper's zero pose (on the optical reference
  /// recording a zero-pose capture left -1.4/-1.7 deg at the hips and +3.7/+3.3 at the knees).
  static StandingPosture Neutral() { return {3, 5, 2, 10, 0}; }
  /// The paper's reference pose: every joint at zero.
  static StandingPosture Zero() { return {}; }
  /// "neutral", "zero", or four or five numbers "hip knee ankle elbow [knee_rotation]" (deg, each
  /// within +-45). Throws
  /// std::invalid_argument saying what is wrong.
  static StandingPosture Parse(const std::string& text);
  /// "hip knee ankle elbow knee_rotation" (what Parse reads back).
  std::string ToString() const;
  /// Segment orientations (W = NED, facing north) of a wearer standing so.
  SegmentArray Pose() const;
};

/// Per-wearer sensor-to-segment offsets (Eq. 26) and the untracked-segment rule.
class SensorAlignment {
 public:
  /// Eq. 26. q_sensor[s]: the filter's sensor orientation (sensor in W) for every segment that has
  /// a sensor, std::nullopt for the others, while the wearer stands in the reference pose facing
  /// heading_rad (rotation about down from north; 0 = north, the paper's reference position).
  /// `pose`: the segments' orientations (facing north) in the posture the wearer stands in
  /// (StandingPosture::Pose(); the default, all identity, is the paper's zero pose):
  /// q_offset = q_sensor^-1 Rz(heading) pose.
  void Capture(const std::array<std::optional<Quat>, kSegments>& q_sensor, double heading_rad = 0,
               const SegmentArray& pose = StandingPosture::Zero().Pose());
  /// Heading alignment: the wearer (upright, any arm pose) faces heading_rad now. Every tracked
  /// segment's offset is turned about the vertical so that its forward (x) axis points there, so all
  /// segments share one forward direction again (their filters' headings drift apart).
  void AlignHeading(const std::array<std::optional<Quat>, kSegments>& q_sensor, double heading_rad);
  bool captured() const { return captured_; }
  bool has_sensor(Segment s) const { return offset_[static_cast<int>(s)].has_value(); }
  /// q_offset of a segment (identity when it has none).
  Quat offset(Segment s) const { return offset_[static_cast<int>(s)].value_or(Quat::Identity()); }
  double heading() const { return heading_; }
  /// The offsets as captured (std::nullopt: no sensor then), for persisting.
  const std::array<std::optional<Quat>, kSegments>& offsets() const { return offset_; }
  /// A captured alignment saved earlier (the offsets are body-fixed: they hold across filter
  /// restarts and process restarts while the sensors stay strapped on).
  void Restore(const std::array<std::optional<Quat>, kSegments>& offsets, double heading_rad);

  /// Functional calibration of a hinge (hinge_axis.h): `axis_S`, the joint's axis in segment s's
  /// sensor frame, becomes the segment's lateral (y) axis: the offset is turned by the least
  /// rotation that takes its y axis there (the sign kept: the axis is found up to it), leaving
  /// the flexion's zero alone. A known mounting is left alone. False when s has no offset.
  bool AlignToHinge(Segment s, Vec3 axis_S);
  /// The segment's lateral (y) axis in its sensor's frame (from the offset), if it has one.
  std::optional<Vec3> LateralAxisInSensor(Segment s) const;

  /// A known mounting: the sensor's orientation in the segment's frame (q_SegSensor, from a jig or
  /// a measurement). The segment's offset is then its inverse, from the start and for good: a
  /// capture or a heading alignment leaves it alone (the filters' earth frame is absolute).
  void SetKnownMounting(Segment s, const Quat& q_seg_sensor);
  bool known_mounting(Segment s) const { return known_[static_cast<int>(s)].has_value(); }

  /// Segment orientations from the current sensor orientations: q_sensor * q_offset for tracked
  /// segments whose sensor is given, the documented rule for the rest.
  SegmentArray Pose(const std::array<std::optional<Quat>, kSegments>& q_sensor) const;

 private:
  std::array<std::optional<Quat>, kSegments> offset_;
  std::array<std::optional<Quat>, kSegments> known_;  // known mountings (q_SegSensor)
  void ApplyKnown();
  double heading_ = 0;
  bool captured_ = false;
};

/// The contact points, in this order: left heel, left toe, right heel, right toe.
enum class ContactPoint : int { kLeftHeel = 0, kLeftToe = 1, kRightHeel = 2, kRightToe = 3 };
inline constexpr int kContactPoints = 4;

/// A point of each foot in W relative to the root: heel (below the ankle on the sole) and toe.
std::array<Vec3, kContactPoints> ContactPoints(const BodyModel& body, const SegmentArray& q_WS, const Joints& rel);

/// Rotation about the NED down axis by psi (rad): the heading rotation.
Quat HeadingRotation(double psi);
/// Heading (rad) of the horizontal projection of a frame's forward (x) axis.
double ForwardHeading(const Quat& q_WS);

}  // namespace mocap::body
