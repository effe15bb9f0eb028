#include "mocap/body/body_model.h"

#include <cmath>
#include <stdexcept>
#include <sstream>
#include <string>
#include <vector>

namespace mocap::body {
namespace {
constexpr Segment kAll[kSegments] = {
    Segment::kPelvis,      Segment::kChest,       Segment::kHead,        Segment::kLeftUpperArm,
    Segment::kLeftForearm, Segment::kLeftHand,    Segment::kRightUpperArm, Segment::kRightForearm,
    Segment::kRightHand,   Segment::kLeftThigh,   Segment::kLeftShank,   Segment::kLeftFoot,
    Segment::kRightThigh,  Segment::kRightShank,  Segment::kRightFoot};
}  // namespace

BodyDimensions BodyDimensions::FromHeight(double h) {
  if (!(h >= 0.5 && h <= 2.5))
    throw std::invalid_argument("height must be in [0.5, 2.5] m, got " + std::to_string(h));
  BodyDimensions d;
  auto L = [&](Segment s, double f) { d.length[static_cast<int>(s)] = f * h; };
  L(Segment::kPelvis, 0.072);
  L(Segment::kChest, 0.216);
  L(Segment::kHead, 0.182);
  for (Segment s : {Segment::kLeftUpperArm, Segment::kRightUpperArm}) L(s, 0.186);
  for (Segment s : {Segment::kLeftForearm, Segment::kRightForearm}) L(s, 0.146);
  for (Segment s : {Segment::kLeftHand, Segment::kRightHand}) L(s, 0.108);
  for (Segment s : {Segment::kLeftThigh, Segment::kRightThigh}) L(s, 0.245);
  for (Segment s : {Segment::kLeftShank, Segment::kRightShank}) L(s, 0.246);
  for (Segment s : {Segment::kLeftFoot, Segment::kRightFoot}) L(s, 0.152);
  d.hip_half_width = 0.055 * h;
  d.shoulder_half_width = 0.1295 * h;
  d.foot_drop = 0.039 * h;
  d.height = h;
  return d;
}

std::optional<Sex> SexFromName(const std::string& name) {
  if (name == "female") return Sex::kFemale;
  if (name == "male") return Sex::kMale;
  if (name == "unspecified") return Sex::kUnspecified;
  return std::nullopt;
}

const char* SexName(Sex s) {
  switch (s) {
    case Sex::kFemale: return "female";
    case Sex::kMale: return "male";
    default: return "unspecified";
  }
}

BodyDimensions BodyDimensions::FromStature(double h, Sex sex) {
  BodyDimensions d = FromHeight(h);  // validates h; widths and ankle height (Winter)
  d.sex = sex;
  if (sex == Sex::kUnspecified) return d;
  const bool f = sex == Sex::kFemale;
  // de Leva (1996) Table 4, mm, and the sample's mean stature.
  const double ref = f ? 1735.0 : 1741.0;
  const double thigh = f ? 368.5 : 422.2, shank = f ? 432.3 : 434.0, foot = f ? 228.3 : 258.1;
  const double upper_arm = f ? 275.1 : 281.7, forearm = f ? 264.3 : 268.9, hand = f ? 170.1 : 187.9;
  const double trunk = f ? 614.8 : 603.3, lower_trunk = f ? 181.5 : 145.7, head = f ? 243.7 : 242.9;
  const double k = h / (ref / 1000.0) / 1000.0;  // mm of the table -> m of this wearer
  auto L = [&](Segment s, double mm) { d.length[static_cast<int>(s)] = mm * k; };
  for (Segment s : {Segment::kLeftThigh, Segment::kRightThigh}) L(s, thigh);
  for (Segment s : {Segment::kLeftShank, Segment::kRightShank}) L(s, shank);
  for (Segment s : {Segment::kLeftFoot, Segment::kRightFoot}) L(s, foot);
  for (Segment s : {Segment::kLeftUpperArm, Segment::kRightUpperArm}) L(s, upper_arm);
  for (Segment s : {Segment::kLeftForearm, Segment::kRightForearm}) L(s, forearm);
  for (Segment s : {Segment::kLeftHand, Segment::kRightHand}) L(s, hand);
  L(Segment::kPelvis, lower_trunk);
  L(Segment::kChest, trunk - lower_trunk);
  L(Segment::kHead, head);
  // The vertical chain to the stature exactly.
  const Segment vertical[] = {Segment::kLeftShank, Segment::kLeftThigh, Segment::kPelvis, Segment::kChest, Segment::kHead};
  double sum = 0;
  for (Segment s : vertical) sum += d.length[static_cast<int>(s)];
  const double scale = (h - d.foot_drop) / sum;
  for (Segment s : {Segment::kLeftShank, Segment::kRightShank, Segment::kLeftThigh, Segment::kRightThigh,
                    Segment::kPelvis, Segment::kChest, Segment::kHead})
    d.length[static_cast<int>(s)] *= scale;
  return d;
}

SegmentInertia InertiaOf(Segment s, Sex sex) {
  // de Leva (1996) Table 4: mass %, centre of mass % from the inboard end (see the header).
  struct Row {
    double mass_f, mass_m, com_f, com_m;
  };
  Row r{};
  switch (s) {
    case Segment::kHead: r = {6.68, 6.94, 100 - 48.41, 100 - 50.02}; break;
    case Segment::kPelvis: r = {12.47, 11.17, 100 - 49.20, 100 - 61.15}; break;
    case Segment::kChest: r = {30.10, 32.29, 50.4, 49.3}; break;  // upper + middle trunk, from OMPH
    case Segment::kLeftUpperArm:
    case Segment::kRightUpperArm: r = {2.55, 2.71, 57.54, 57.72}; break;
    case Segment::kLeftForearm:
    case Segment::kRightForearm: r = {1.38, 1.62, 45.59, 45.74}; break;
    case Segment::kLeftHand:
    case Segment::kRightHand: r = {0.56, 0.61, 34.27, 36.24}; break;
    case Segment::kLeftThigh:
    case Segment::kRightThigh: r = {14.78, 14.16, 36.12, 40.95}; break;
    case Segment::kLeftShank:
    case Segment::kRightShank: r = {4.81, 4.33, 44.16, 44.59}; break;
    case Segment::kLeftFoot:
    case Segment::kRightFoot: r = {1.29, 1.37, 40.14, 44.15}; break;
    default: break;
  }
  const double w = sex == Sex::kFemale ? 1.0 : sex == Sex::kMale ? 0.0 : 0.5;
  return {(w * r.mass_f + (1 - w) * r.mass_m) / 100.0, (w * r.com_f + (1 - w) * r.com_m) / 100.0};
}

Vec3 BodyModel::CenterOfMass(const Joints& j) const {
  Vec3 sum;
  double m = 0;
  for (Segment s : kAll) {
    const int i = Index(s);
    const SegmentInertia in = InertiaOf(s, dims_.sex);
    sum += in.mass_fraction * (j.inboard[i] + in.com_fraction * (j.outboard[i] - j.inboard[i]));
    m += in.mass_fraction;
  }
  return (1.0 / m) * sum;
}

void BodyDimensions::Validate() const {
  for (int i = 0; i < kSegments; ++i)
    if (!(length[i] > 0))
      throw std::invalid_argument("body.length." + std::string(SegmentName(static_cast<Segment>(i))) +
                                  " must be > 0 m");
  if (!(hip_half_width > 0)) throw std::invalid_argument("body.hip_half_width must be > 0 m");
  if (!(shoulder_half_width > 0)) throw std::invalid_argument("body.shoulder_half_width must be > 0 m");
  if (!(foot_drop >= 0)) throw std::invalid_argument("body.foot_drop must be >= 0 m");
  if (!(hip_drop >= 0 && hip_drop < 0.5)) throw std::invalid_argument("body.hip_drop must be in [0, 0.5) m");
  if (!(mass_kg == 0 || (mass_kg >= 2 && mass_kg <= 500))) throw std::invalid_argument("body.mass must be 0 (unknown) or in [2, 500] kg");
}

std::optional<Segment> BodyModel::Parent(Segment s) {
  switch (s) {
    case Segment::kPelvis: return std::nullopt;
    case Segment::kChest: return Segment::kPelvis;
    case Segment::kHead: return Segment::kChest;
    case Segment::kLeftUpperArm:
    case Segment::kRightUpperArm: return Segment::kChest;
    case Segment::kLeftForearm: return Segment::kLeftUpperArm;
    case Segment::kLeftHand: return Segment::kLeftForearm;
    case Segment::kRightForearm: return Segment::kRightUpperArm;
    case Segment::kRightHand: return Segment::kRightForearm;
    case Segment::kLeftThigh:
    case Segment::kRightThigh: return Segment::kPelvis;
    case Segment::kLeftShank: return Segment::kLeftThigh;
    case Segment::kLeftFoot: return Segment::kLeftShank;
    case Segment::kRightShank: return Segment::kRightThigh;
    case Segment::kRightFoot: return Segment::kRightShank;
  }
  return std::nullopt;
}

BodyModel::BodyModel(const BodyDimensions& d) : dims_(d) {
  d.Validate();
  auto len = [&](Segment s) { return d.length[Index(s)]; };
  // Bones in the reference pose (NED: x forward, y right, z down). The spine and head point up,
  // limbs hang down, the feet point forward and down to the sole.
  bone_[Index(Segment::kPelvis)] = {0, 0, -len(Segment::kPelvis)};
  bone_[Index(Segment::kChest)] = {0, 0, -len(Segment::kChest)};
  bone_[Index(Segment::kHead)] = {0, 0, -len(Segment::kHead)};
  for (Segment s : {Segment::kLeftUpperArm, Segment::kRightUpperArm, Segment::kLeftForearm, Segment::kRightForearm,
                    Segment::kLeftHand, Segment::kRightHand, Segment::kLeftThigh, Segment::kRightThigh,
                    Segment::kLeftShank, Segment::kRightShank})
    bone_[Index(s)] = {0, 0, len(s)};
  for (Segment s : {Segment::kLeftFoot, Segment::kRightFoot}) {
    const double f = len(s), drop = std::min(d.foot_drop, 0.9 * f);
    bone_[Index(s)] = {std::sqrt(f * f - drop * drop), 0, drop};  // heel-ankle axis to the toes
  }
  // Attachments (parent frame, from the parent's inboard end). Left is -y (west when facing north).
  attach_[Index(Segment::kPelvis)] = {0, 0, 0};
  attach_[Index(Segment::kChest)] = bone_[Index(Segment::kPelvis)];
  attach_[Index(Segment::kHead)] = bone_[Index(Segment::kChest)];
  attach_[Index(Segment::kLeftUpperArm)] = bone_[Index(Segment::kChest)] + Vec3{0, -d.shoulder_half_width, 0};
  attach_[Index(Segment::kRightUpperArm)] = bone_[Index(Segment::kChest)] + Vec3{0, d.shoulder_half_width, 0};
  attach_[Index(Segment::kLeftThigh)] = {0, -d.hip_half_width, d.hip_drop};
  attach_[Index(Segment::kRightThigh)] = {0, d.hip_half_width, d.hip_drop};
  for (Segment s : {Segment::kLeftForearm, Segment::kLeftHand, Segment::kRightForearm, Segment::kRightHand,
                    Segment::kLeftShank, Segment::kLeftFoot, Segment::kRightShank, Segment::kRightFoot})
    attach_[Index(s)] = bone_[Index(*Parent(s))];
}

Joints BodyModel::Forward(const SegmentArray& q, Vec3 root) const {
  Joints j;
  // kAll lists every parent before its children.
  for (Segment s : kAll) {
    const int i = Index(s);
    const auto p = Parent(s);
    j.inboard[i] = p ? j.inboard[Index(*p)] + Rotate(q[Index(*p)], attach_[i]) : root;
    j.outboard[i] = j.inboard[i] + Rotate(q[i], bone_[i]);
  }
  return j;
}

Vec3 BodyModel::Vertex(Segment s, const Quat& q_sensor, const Quat& q_offset, Vec3 v, const Joints& joints) const {
  // q_sensor * (q_offset * v * q_offset*) * q_sensor*  (Eq. 25), then the inboard end.
  return joints.inboard[Index(s)] + Rotate(q_sensor, Rotate(q_offset, v));
}

Quat HeadingRotation(double psi) { return FromAxisAngle({0, 0, 1}, psi); }

double ForwardHeading(const Quat& q) {
  const Vec3 x = Rotate(q, {1, 0, 0});
  return std::atan2(x.y, x.x);
}

void SensorAlignment::SetKnownMounting(Segment s, const Quat& q_seg_sensor) {
  known_[static_cast<int>(s)] = Normalized(q_seg_sensor);
  ApplyKnown();
}

bool SensorAlignment::AlignToHinge(Segment s, Vec3 axis_S) {
  const int i = static_cast<int>(s);
  if (!offset_[i] || known_[i] || !(Norm(axis_S) > 0)) return false;
  const Vec3 y = Rotate(*offset_[i], Vec3{0, 1, 0});
  Vec3 j = Normalized(axis_S);
  if (Dot(j, y) < 0) j = -1.0 * j;
  offset_[i] = Normalized(FromTwoVectors(y, j) * *offset_[i]);
  return true;
}

std::optional<Vec3> SensorAlignment::LateralAxisInSensor(Segment s) const {
  const auto& o = offset_[static_cast<int>(s)];
  if (!o) return std::nullopt;
  return Rotate(*o, Vec3{0, 1, 0});
}

void SensorAlignment::ApplyKnown() {
  for (int i = 0; i < kSegments; ++i)
    if (known_[i]) offset_[i] = Conj(*known_[i]);
}

StandingPosture StandingPosture::Parse(const std::string& text) {
  if (text == "neutral") return Neutral();
  if (text == "zero") return Zero();
  std::istringstream in(text);
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  if (!in.eof() || (v.size() != 4 && v.size() != 5))
    throw std::invalid_argument("'" + text + "' is not neutral, zero or the angles 'hip knee ankle elbow [knee_rotation]' (deg)");
  StandingPosture p{v[0], v[1], v[2], v[3], v.size() == 5 ? v[4] : 0.0};
  for (double a : {p.hip_flexion, p.knee_flexion, p.ankle_dorsiflexion, p.elbow_flexion, p.knee_rotation})
    if (!(std::fabs(a) <= 45)) throw std::invalid_argument("'" + text + "': each angle must be within +-45 deg");
  return p;
}

std::string StandingPosture::ToString() const {
  std::ostringstream o;
  o << hip_flexion << " " << knee_flexion << " " << ankle_dorsiflexion << " " << elbow_flexion << " " << knee_rotation;
  return o.str();
}

SegmentArray StandingPosture::Pose() const {
  // Flexion turns a segment about the lateral (y, right) axis: + swings a limb's lower end
  // forward (joint_angles.h); the knee's flexion swings the shank back, the ankle's dorsiflexion
  // lifts the toes.
  constexpr double kDeg = M_PI / 180;
  auto pitch = [](double deg) { return FromAxisAngle({0, 1, 0}, deg * kDeg); };
  SegmentArray q;
  q.fill(Quat::Identity());
  for (Segment s : {Segment::kLeftThigh, Segment::kRightThigh}) q[static_cast<int>(s)] = pitch(hip_flexion);
  // Internal rotation turns the front toward the midline: about +z (down) on the left, -z on the right.
  const Quat in_l = FromAxisAngle({0, 0, 1}, knee_rotation * kDeg), in_r = FromAxisAngle({0, 0, 1}, -knee_rotation * kDeg);
  q[static_cast<int>(Segment::kLeftShank)] = pitch(hip_flexion - knee_flexion) * in_l;
  q[static_cast<int>(Segment::kRightShank)] = pitch(hip_flexion - knee_flexion) * in_r;
  q[static_cast<int>(Segment::kLeftFoot)] = pitch(hip_flexion - knee_flexion) * in_l * pitch(ankle_dorsiflexion);
  q[static_cast<int>(Segment::kRightFoot)] = pitch(hip_flexion - knee_flexion) * in_r * pitch(ankle_dorsiflexion);
  for (Segment s : {Segment::kLeftForearm, Segment::kRightForearm, Segment::kLeftHand, Segment::kRightHand})
    q[static_cast<int>(s)] = pitch(elbow_flexion);
  return q;
}

void SensorAlignment::Capture(const std::array<std::optional<Quat>, kSegments>& q_sensor, double heading,
                              const SegmentArray& pose) {
  const Quat ref = HeadingRotation(heading);
  for (int i = 0; i < kSegments; ++i)
    offset_[i] = q_sensor[i] ? std::optional<Quat>(Normalized(Conj(*q_sensor[i]) * ref * pose[i]))
                             : std::nullopt;
  ApplyKnown();
  heading_ = heading;
  captured_ = true;
}

void SensorAlignment::Restore(const std::array<std::optional<Quat>, kSegments>& offsets, double heading) {
  offset_ = offsets;
  for (auto& o : offset_)
    if (o) o = Normalized(*o);
  ApplyKnown();
  heading_ = heading;
  captured_ = true;
}

void SensorAlignment::AlignHeading(const std::array<std::optional<Quat>, kSegments>& q_sensor, double heading) {
  for (int i = 0; i < kSegments; ++i) {
    if (!offset_[i] || !q_sensor[i] || known_[i]) continue;
    const Quat q_seg = *q_sensor[i] * *offset_[i];
    // Turn the segment about the world vertical by (heading - its heading): q' = Rz(d) q_seg.
    const Quat turn = HeadingRotation(heading - ForwardHeading(q_seg));
    offset_[i] = Normalized(Conj(*q_sensor[i]) * turn * q_seg);
  }
  heading_ = heading;
}

SegmentArray SensorAlignment::Pose(const std::array<std::optional<Quat>, kSegments>& q_sensor) const {
  SegmentArray q;
  std::array<bool, kSegments> known{};
  for (int i = 0; i < kSegments; ++i) {
    if (offset_[i] && q_sensor[i]) {
      q[i] = Normalized(*q_sensor[i] * *offset_[i]);
      known[i] = true;
    }
  }
  const int pelvis = static_cast<int>(Segment::kPelvis), chest = static_cast<int>(Segment::kChest);
  if (!known[pelvis]) {
    q[pelvis] = known[chest] ? q[chest] : HeadingRotation(heading_);
    known[pelvis] = true;
  }
  for (Segment s : kAll) {
    const int i = static_cast<int>(s);
    if (!known[i]) q[i] = q[static_cast<int>(*BodyModel::Parent(s))];  // parents come first in kAll
  }
  return q;
}

std::array<Vec3, kContactPoints> ContactPoints(const BodyModel& body, const SegmentArray& q, const Joints& rel) {
  std::array<Vec3, kContactPoints> p;
  const Segment feet[2] = {Segment::kLeftFoot, Segment::kRightFoot};
  for (int k = 0; k < 2; ++k) {
    const int f = static_cast<int>(feet[k]);
    // The heel: below the ankle on the sole (the bone's drop); the toe: the foot's outboard end.
    p[2 * k] = rel.inboard[f] + Rotate(q[f], Vec3{0, 0, body.Bone(feet[k]).z});
    p[2 * k + 1] = rel.outboard[f];
  }
  return p;
}

}  // namespace mocap::body
