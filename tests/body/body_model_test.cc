// The paper's body model by analytic cases.
#include "mocap/body/body_model.h"
#include "mocap/body/hinge_axis.h"

#include <gtest/gtest.h>

#include <random>

namespace mocap::body {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kTol = 1e-12;  // a few products of unit quaternions and metre-scale vectors

std::array<std::optional<Quat>, kSegments> AllSensors(const SegmentArray& q_WS, const SegmentArray& mount) {
  std::array<std::optional<Quat>, kSegments> out;
  for (int i = 0; i < kSegments; ++i) out[i] = q_WS[i] * mount[i];  // q_sensor = q_WSeg q_SegSensor
  return out;
}

SegmentArray RandomMounts(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  SegmentArray m;
  for (auto& q : m) q = Normalized(Quat{n(rng), n(rng), n(rng), n(rng)});
  return m;
}

SegmentArray Identity() {
  SegmentArray q;
  q.fill(Quat::Identity());
  return q;
}

void ExpectVec(Vec3 a, Vec3 b, double tol, const char* what) {
  EXPECT_NEAR(a.x, b.x, tol) << what;
  EXPECT_NEAR(a.y, b.y, tol) << what;
  EXPECT_NEAR(a.z, b.z, tol) << what;
}

TEST(BodyModel, ReferencePoseCaptureGivesIdentitySegmentRotations) {
  // Eq. 26: sensors mounted at arbitrary angles; captured in the reference pose, every segment's
  // q_sensor * q_offset is the identity (up to q == -q).
  const SegmentArray mount = RandomMounts(1);
  const auto sensors = AllSensors(Identity(), mount);
  SensorAlignment a;
  a.Capture(sensors);
  const SegmentArray pose = a.Pose(sensors);
  for (int i = 0; i < kSegments; ++i) EXPECT_LT(Angle(pose[i]), 1e-12) << i;
  // The offset is the inverse of the sensor orientation.
  EXPECT_LT(AngleBetween(a.offset(Segment::kHead), Conj(*sensors[2])), 1e-12);
}

TEST(BodyModel, ElbowFlexionMovesTheWristForwardByTheForearmLength) {
  // Right forearm turned 90 deg about east (y): its bone (0, 0, L) points north. The wrist is at
  // elbow + (L, 0, 0); the untracked hand follows the forearm, its tip L_hand further north.
  const BodyModel body(BodyDimensions::FromHeight(1.80));
  const SegmentArray mount = RandomMounts(2);
  auto sensors = AllSensors(Identity(), mount);
  sensors[static_cast<int>(Segment::kRightHand)].reset();
  SensorAlignment a;
  a.Capture(sensors);
  SegmentArray q = Identity();
  q[static_cast<int>(Segment::kRightForearm)] = FromAxisAngle({0, 1, 0}, 90 * kDeg);
  auto moved = AllSensors(q, mount);
  moved[static_cast<int>(Segment::kRightHand)].reset();
  const Joints j = body.Forward(a.Pose(moved), {0, 0, 0});
  const int fa = static_cast<int>(Segment::kRightForearm), hand = static_cast<int>(Segment::kRightHand);
  const double L = body.dims().length[fa], Lh = body.dims().length[hand];
  ExpectVec(j.outboard[fa], j.inboard[fa] + Vec3{L, 0, 0}, kTol, "wrist");
  ExpectVec(j.inboard[hand], j.outboard[fa], kTol, "hand attaches at the wrist");
  ExpectVec(j.outboard[hand], j.outboard[fa] + Vec3{Lh, 0, 0}, kTol, "hand tip");
  // The elbow did not move: the upper arm still hangs straight down from the right shoulder.
  const int ua = static_cast<int>(Segment::kRightUpperArm);
  ExpectVec(j.inboard[fa], j.inboard[ua] + Vec3{0, 0, body.dims().length[ua]}, kTol, "elbow");
  EXPECT_GT(j.inboard[ua].y, 0);  // right = east
}

TEST(BodyModel, ProportionsFromHeightStandUpright) {
  // Reference pose: head top to sole = the standing height; the hips at 0.53 H; the feet point
  // forward; shoulder and hip spacing as in the ratios.
  for (double H : {1.55, 1.80, 2.02}) {
    const BodyModel body(BodyDimensions::FromHeight(H));
    const Joints j = body.Forward(Identity(), {0, 0, 0});
    const double top = j.outboard[static_cast<int>(Segment::kHead)].z;
    const double sole = j.outboard[static_cast<int>(Segment::kLeftFoot)].z;
    EXPECT_NEAR(sole - top, H, 1e-9);
    EXPECT_NEAR(sole, 0.53 * H, 1e-9);  // root above the sole (z down)
    EXPECT_GT(j.outboard[static_cast<int>(Segment::kLeftFoot)].x, j.inboard[static_cast<int>(Segment::kLeftFoot)].x);
    const Vec3 ls = j.inboard[static_cast<int>(Segment::kLeftUpperArm)], rs = j.inboard[static_cast<int>(Segment::kRightUpperArm)];
    EXPECT_NEAR(rs.y - ls.y, 0.259 * H, 1e-9);
    const Vec3 lh = j.inboard[static_cast<int>(Segment::kLeftThigh)], rh = j.inboard[static_cast<int>(Segment::kRightThigh)];
    EXPECT_NEAR(rh.y - lh.y, 0.11 * H, 1e-9);
  }
  EXPECT_THROW(BodyDimensions::FromHeight(0.2), std::invalid_argument);
  BodyDimensions d = BodyDimensions::FromHeight(1.7);
  d.length[static_cast<int>(Segment::kLeftShank)] = 0;
  try {
    BodyModel b(d);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("body.length.l_shank"), std::string::npos) << e.what();
  }
}

// The published table (Winter, Biomechanics and Motor Control of Human Movement, segment lengths
// as fractions of the standing height H), row by row.
TEST(BodyModel, TheBodyFromAStatureIsWintersTable) {
  const struct {
    Segment s;
    double ratio;
  } table[] = {{Segment::kLeftThigh, 0.245},    {Segment::kRightThigh, 0.245},    {Segment::kLeftShank, 0.246},
               {Segment::kRightShank, 0.246},   {Segment::kLeftFoot, 0.152},      {Segment::kRightFoot, 0.152},
               {Segment::kLeftUpperArm, 0.186}, {Segment::kRightUpperArm, 0.186}, {Segment::kLeftForearm, 0.146},
               {Segment::kRightForearm, 0.146}, {Segment::kLeftHand, 0.108},      {Segment::kRightHand, 0.108},
               {Segment::kPelvis, 0.072},       {Segment::kChest, 0.216},         {Segment::kHead, 0.182}};
  for (double H : {1.50, 1.75, 1.95}) {
    const BodyDimensions d = BodyDimensions::FromHeight(H);
    for (const auto& row : table)
      EXPECT_NEAR(d.length[static_cast<int>(row.s)] / H, row.ratio, 1e-12) << SegmentName(row.s) << " at " << H;
    EXPECT_NEAR(d.foot_drop / H, 0.039, 1e-12);
    EXPECT_NEAR(2 * d.shoulder_half_width / H, 0.259, 1e-12);
    EXPECT_NEAR(2 * d.hip_half_width / H, 0.110, 1e-12);
    EXPECT_EQ(d.hip_drop, 0);
    EXPECT_EQ(d.height, H);
  }
}

// de Leva (1996) Table 4, by sex: the limbs are the table's lengths scaled by stature (its sample's
// mean stature 1735 mm female, 1741 mm male), the vertical chain is scaled to the stature exactly.
TEST(BodyModel, TheBodyFromStatureAndSexIsDeLevasTable) {
  const struct {
    Sex sex;
    double ref_mm, thigh, shank, foot, upper_arm, forearm, hand, trunk, lower_trunk, head;
  } rows[] = {{Sex::kFemale, 1735, 368.5, 432.3, 228.3, 275.1, 264.3, 170.1, 614.8, 181.5, 243.7},
              {Sex::kMale, 1741, 422.2, 434.0, 258.1, 281.7, 268.9, 187.9, 603.3, 145.7, 242.9}};
  auto len = [](const BodyDimensions& d, Segment s) { return d.length[static_cast<int>(s)]; };
  for (const auto& r : rows)
    for (double H : {1.55, 1.75, 1.95}) {
      const BodyDimensions d = BodyDimensions::FromStature(H, r.sex);
      const double k = H / r.ref_mm;  // m per table mm
      SCOPED_TRACE(std::string(SexName(r.sex)) + " " + std::to_string(H));
      EXPECT_NEAR(len(d, Segment::kLeftFoot), r.foot * k, 1e-12);
      EXPECT_NEAR(len(d, Segment::kRightUpperArm), r.upper_arm * k, 1e-12);
      EXPECT_NEAR(len(d, Segment::kLeftForearm), r.forearm * k, 1e-12);
      EXPECT_NEAR(len(d, Segment::kRightHand), r.hand * k, 1e-12);
      // The vertical chain keeps the table's proportions among its segments ...
      const double c = len(d, Segment::kLeftThigh) / (r.thigh * k);
      EXPECT_NEAR(len(d, Segment::kRightShank) / (r.shank * k), c, 1e-12);
      EXPECT_NEAR(len(d, Segment::kPelvis) / (r.lower_trunk * k), c, 1e-12);
      EXPECT_NEAR(len(d, Segment::kChest) / ((r.trunk - r.lower_trunk) * k), c, 1e-12);
      EXPECT_NEAR(len(d, Segment::kHead) / (r.head * k), c, 1e-12);
      EXPECT_NEAR(c, r.sex == Sex::kFemale ? 1.004 : 0.983, 0.003);  // the spine's curves
      // ... and stands exactly as tall as the wearer.
      const BodyModel body(d);
      const Joints j = body.Forward(Identity(), {0, 0, 0});
      EXPECT_NEAR(j.outboard[static_cast<int>(Segment::kLeftFoot)].z - j.outboard[static_cast<int>(Segment::kHead)].z, H, 1e-9);
      EXPECT_EQ(d.sex, r.sex);
    }
  // The women's thighs are shorter, their trunks longer: different bodies of one stature.
  EXPECT_LT(BodyDimensions::FromStature(1.7, Sex::kFemale).length[static_cast<int>(Segment::kLeftThigh)],
            BodyDimensions::FromStature(1.7, Sex::kMale).length[static_cast<int>(Segment::kLeftThigh)] - 0.04);
  // Unspecified: Winter's.
  EXPECT_EQ(BodyDimensions::FromStature(1.7, Sex::kUnspecified).length, BodyDimensions::FromHeight(1.7).length);
  EXPECT_EQ(SexFromName("female"), Sex::kFemale);
  EXPECT_FALSE(SexFromName("f").has_value());
}

TEST(BodyModel, MassesSumToOneAndTheStandingCentreOfMassIsAtHalfTheStatureAndAbove) {
  for (Sex sex : {Sex::kFemale, Sex::kMale, Sex::kUnspecified}) {
    double m = 0;
    for (int i = 0; i < kSegments; ++i) m += InertiaOf(static_cast<Segment>(i), sex).mass_fraction;
    EXPECT_NEAR(m, 1.0, 0.001) << SexName(sex);
    const BodyModel body(BodyDimensions::FromStature(1.75, sex));
    const Joints j = body.Forward(Identity(), {0, 0, 0});
    const double sole = j.outboard[static_cast<int>(Segment::kLeftFoot)].z;
    const Vec3 com = body.CenterOfMass(j);
    const double height = (sole - com.z) / 1.75;  // z down
    std::printf("%s: standing centre of mass at %.3f of the stature\n", SexName(sex), height);
    EXPECT_GT(height, 0.53);  // 0.55-0.57 measured in standing adults
    EXPECT_LT(height, 0.59);
    EXPECT_NEAR(com.y, 0, 1e-9);  // on the midline
    // Raising both arms forward to horizontal moves it forward and up.
    SegmentArray q = Identity();
    for (Segment s : {Segment::kLeftUpperArm, Segment::kLeftForearm, Segment::kLeftHand, Segment::kRightUpperArm,
                      Segment::kRightForearm, Segment::kRightHand})
      q[static_cast<int>(s)] = FromRotationVector({0, M_PI / 2, 0});
    const Vec3 raised = body.CenterOfMass(body.Forward(q, {0, 0, 0}));
    EXPECT_GT(raised.x, com.x + 0.02);
    EXPECT_LT(raised.z, com.z - 0.01);
  }
}

TEST(BodyModel, ForwardKinematicsChainsFromTheRootInTheEarthFrame) {
  // Whole body leaning forward 30 deg about the hips (pelvis and everything above rotated about
  // east), root at (10, -5, -1): the head top is at root + R (0, 0, -(pelvis+chest+head)).
  const BodyModel body(BodyDimensions::FromHeight(1.75));
  SegmentArray q = Identity();
  const Quat lean = FromAxisAngle({0, 1, 0}, -30 * kDeg);  // top toward north
  for (Segment s : {Segment::kPelvis, Segment::kChest, Segment::kHead, Segment::kLeftUpperArm, Segment::kLeftForearm,
                    Segment::kLeftHand, Segment::kRightUpperArm, Segment::kRightForearm, Segment::kRightHand})
    q[static_cast<int>(s)] = lean;
  const Vec3 root{10, -5, -1};
  const Joints j = body.Forward(q, root);
  const auto& L = body.dims().length;
  const double up = L[0] + L[1] + L[2];
  ExpectVec(j.outboard[static_cast<int>(Segment::kHead)], root + Rotate(lean, Vec3{0, 0, -up}), 1e-12, "head top");
  EXPECT_GT(j.outboard[static_cast<int>(Segment::kHead)].x, root.x);  // leaning north
  // Legs unchanged: the sole is straight below the hip joints.
  ExpectVec(j.outboard[static_cast<int>(Segment::kLeftShank)],
            j.inboard[static_cast<int>(Segment::kLeftThigh)] + Vec3{0, 0, L[9] + L[10]}, 1e-12, "ankle");
  // Eq. 25 for the head's end vertex equals the FK result.
  const Quat mount = FromEulerZYX({0.3, 0.2, 0.1});
  const Quat q_sensor = lean * mount, q_offset = Conj(mount);
  ExpectVec(body.Vertex(Segment::kHead, q_sensor, q_offset, body.Bone(Segment::kHead), j),
            j.outboard[static_cast<int>(Segment::kHead)], 1e-12, "Eq. 25 vertex");
}

TEST(BodyModel, HeadingAlignmentSharesOneForwardDirection) {
  // Capture facing east (90 deg): every segment's reference orientation is Rz(90).
  const SegmentArray mount = RandomMounts(3);
  SegmentArray ref;
  ref.fill(HeadingRotation(90 * kDeg));
  SensorAlignment a;
  a.Capture(AllSensors(ref, mount), 90 * kDeg);
  for (const Quat& q : a.Pose(AllSensors(ref, mount))) EXPECT_NEAR(ForwardHeading(q) / kDeg, 90.0, 1e-9);
  // Later the sensors' headings drift apart (-4..+4 deg each, about the world vertical); the
  // wearer faces 45 deg and the heading alignment makes every segment point there again, tilt kept.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> drift(-4 * kDeg, 4 * kDeg);
  SegmentArray now;
  now.fill(HeadingRotation(45 * kDeg) * FromAxisAngle({1, 0, 0}, 5 * kDeg));  // slight roll
  auto sensors = AllSensors(now, mount);
  for (auto& s : sensors) s = HeadingRotation(drift(rng)) * *s;
  a.AlignHeading(sensors, 45 * kDeg);
  for (const Quat& q : a.Pose(sensors)) {
    EXPECT_NEAR(ForwardHeading(q) / kDeg, 45.0, 1e-9);
    EXPECT_LT(AngleBetween(q, now[0]), 1e-9);
  }
}

TEST(BodyModel, UntrackedSegmentsFollowTheDocumentedRule) {
  // The paper's experiment: three sensors on one arm only.
  const SegmentArray mount = RandomMounts(4);
  std::array<std::optional<Quat>, kSegments> s;
  for (Segment seg : {Segment::kRightUpperArm, Segment::kRightForearm, Segment::kRightHand})
    s[static_cast<int>(seg)] = HeadingRotation(30 * kDeg) * mount[static_cast<int>(seg)];  // facing 30 deg
  SensorAlignment a;
  a.Capture(s, 30 * kDeg);
  const Quat raise = HeadingRotation(30 * kDeg) * FromAxisAngle({1, 0, 0}, -80 * kDeg);  // arm sideways up
  for (Segment seg : {Segment::kRightUpperArm, Segment::kRightForearm, Segment::kRightHand})
    s[static_cast<int>(seg)] = raise * mount[static_cast<int>(seg)];
  const SegmentArray q = a.Pose(s);
  // No pelvis and no chest sensor: the pelvis keeps the reference heading; the rest follow parents.
  EXPECT_LT(AngleBetween(q[static_cast<int>(Segment::kPelvis)], HeadingRotation(30 * kDeg)), 1e-12);
  EXPECT_LT(AngleBetween(q[static_cast<int>(Segment::kHead)], q[static_cast<int>(Segment::kPelvis)]), 1e-12);
  EXPECT_LT(AngleBetween(q[static_cast<int>(Segment::kLeftFoot)], q[static_cast<int>(Segment::kPelvis)]), 1e-12);
  EXPECT_LT(AngleBetween(q[static_cast<int>(Segment::kRightHand)], raise), 1e-12);
  // A missing sample for a tracked segment: it follows its parent for that pose.
  s[static_cast<int>(Segment::kRightHand)].reset();
  EXPECT_LT(AngleBetween(a.Pose(s)[static_cast<int>(Segment::kRightHand)], raise), 1e-12);
  // A chest sensor alone: the untracked pelvis takes the chest's orientation.
  std::array<std::optional<Quat>, kSegments> c;
  c[static_cast<int>(Segment::kChest)] = mount[1];
  SensorAlignment b;
  b.Capture(c);
  c[static_cast<int>(Segment::kChest)] = FromAxisAngle({0, 0, 1}, 1.0) * mount[1];
  EXPECT_LT(AngleBetween(b.Pose(c)[0], FromAxisAngle({0, 0, 1}, 1.0)), 1e-12);
}

}  // namespace
}  // namespace mocap::body

namespace mocap::body {
namespace {

// A hinge between two segments with sensors mounted at random: the parent turns arbitrarily, the
// child follows it and flexes about the axis. The axes come back in each sensor's frame.
TEST(HingeAxis, IdentifiesTheAxisInBothSensorsFrames) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01(0, 1);
  const Vec3 axis_seg{0, 1, 0};  // the hinge is the segments' lateral axis
  const Quat m1 = Normalized(Quat{n01(rng), n01(rng), n01(rng), n01(rng)});  // sensor in segment 1
  const Quat m2 = Normalized(Quat{n01(rng), n01(rng), n01(rng), n01(rng)});
  std::vector<Vec3> g1, g2;
  const double dt = 0.01;
  for (int k = 0; k < 600; ++k) {
    const double t = k * dt;
    const Vec3 w_parent{0.8 * std::sin(1.3 * t), 0.5 * std::cos(0.7 * t), 1.1 * std::sin(0.4 * t + 1)};  // segment 1 frame
    const double flex = 0.6 * std::sin(2 * M_PI * t), flex_rate = 0.6 * 2 * M_PI * std::cos(2 * M_PI * t);
    const Quat q12 = FromAxisAngle(axis_seg, flex);  // segment 2 in segment 1
    const Vec3 w_child = RotateInverse(q12, w_parent) + flex_rate * axis_seg;  // segment 2 frame
    g1.push_back(RotateInverse(m1, w_parent) + 0.01 * Vec3{n01(rng), n01(rng), n01(rng)});
    g2.push_back(RotateInverse(m2, w_child) + 0.01 * Vec3{n01(rng), n01(rng), n01(rng)});
  }
  // Start 20 deg off (a capture's lateral axes in a posture that was not the assumed one).
  const Quat off = FromAxisAngle({0, 0, 1}, 20 * M_PI / 180);
  const auto h = EstimateHingeAxes(g1, g2, RotateInverse(m1, Rotate(off, axis_seg)), RotateInverse(m2, Rotate(off, axis_seg)));
  ASSERT_TRUE(h.has_value());
  const Vec3 t1 = RotateInverse(m1, axis_seg), t2 = RotateInverse(m2, axis_seg);
  EXPECT_LT(std::acos(std::min(1.0, std::fabs(Dot(h->j1, t1)))) * 180 / M_PI, 0.5);
  EXPECT_LT(std::acos(std::min(1.0, std::fabs(Dot(h->j2, t2)))) * 180 / M_PI, 0.5);
  EXPECT_GT(h->excitation, 1.0);
  // Aligning a segment to it: its lateral axis in the sensor frame becomes the hinge, the sign kept.
  SensorAlignment a;
  std::array<std::optional<Quat>, kSegments> qs;
  qs[static_cast<int>(Segment::kLeftThigh)] = Normalized(off * m1);  // captured while turned by `off`
  a.Capture(qs, 0);
  ASSERT_TRUE(a.AlignToHinge(Segment::kLeftThigh, -1.0 * h->j1));
  EXPECT_LT(std::acos(std::min(1.0, Dot(*a.LateralAxisInSensor(Segment::kLeftThigh), t1))) * 180 / M_PI, 0.5);
  EXPECT_FALSE(a.AlignToHinge(Segment::kLeftShank, h->j2));  // no offset there
  // Too few samples, or a joint that does not move: nothing.
  EXPECT_FALSE(EstimateHingeAxes(std::vector<Vec3>(g1.begin(), g1.begin() + 20), std::vector<Vec3>(g2.begin(), g2.begin() + 20),
                                 t1, t2).has_value());
  const std::vector<Vec3> still(200, Vec3{0.01, 0, 0});
  EXPECT_FALSE(EstimateHingeAxes(still, still, t1, t2).has_value());
}

}  // namespace
}  // namespace mocap::body
