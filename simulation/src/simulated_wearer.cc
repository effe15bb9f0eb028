#include "mocap/simulation/simulated_wearer.h"

#include "mocap/body/body_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace mocap::simulation {
using namespace mocap::sensor;

namespace {

constexpr double kUnit = 0.0564444;  // CMU: metres per clip unit

double WrapDeg(double d) {
  d = std::fmod(d + 180.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

// Local rotation of a joint at a frame: the product of its rotation channels in listed order.
Quat LocalRotation(const BvhClip& clip, int joint, int frame) {
  const BvhJoint& j = clip.joints[joint];
  const auto& f = clip.frames[frame];
  Quat r = Quat::Identity();
  for (size_t c = 0; c < j.channels.size(); ++c) {
    const int code = j.channels[c];
    if (code < 3) continue;
    const Vec3 axis = code == 3 ? Vec3{1, 0, 0} : code == 4 ? Vec3{0, 1, 0} : Vec3{0, 0, 1};
    r = r * FromAxisAngle(axis, f[j.first_channel + c] * M_PI / 180.0);
  }
  return r;
}

// The root's position at a frame, NED, m (the clip's position channels).
Vec3 RootPosition(const BvhClip& clip, int frame) {
  const BvhJoint& j = clip.joints[0];
  Vec3 pos = j.offset;
  for (size_t c = 0; c < j.channels.size(); ++c)
    if (j.channels[c] < 3) pos[j.channels[c]] = clip.frames[frame][j.first_channel + c];
  return kUnit * Rotate(ClipToNed(), pos);
}

// The body model's contact points (body::ContactPoints) posed from a clip frame, the root at the
// clip's root position moved by `root_shift`, NED, m.
std::array<Vec3, body::kContactPoints> ClipContactPoints(const BvhClip& clip, const CmuFit& fit, const body::BodyModel& body,
                                                         int frame, Vec3 root_shift = {0, 0, 0}) {
  const auto pose = ForwardKinematics(clip, frame);
  body::SegmentArray q;
  for (int i = 0; i < kNumSegments; ++i) q[i] = Normalized(pose[fit.joint[i]].q_WJ * fit.A[i]);
  return body::ContactPoints(body, q, body.Forward(q, RootPosition(clip, frame) + root_shift));
}

}  // namespace

double TransitionClock::Turn(double t, double* rate) const {
  const double turn = turn_end() - stand;
  const double u = std::clamp((t - stand) / turn, 0.0, 1.0);
  if (rate) *rate = u > 0 && u < 1 ? 0.5 * M_PI / turn * std::sin(M_PI * u) : 0.0;
  return 0.5 * (1 - std::cos(M_PI * u));
}

double TransitionClock::GaitTime(double t, double* rate, double* rate_dot) const {
  const double up = gait_start() - turn_end();
  if (t >= gait_start()) {
    if (rate) *rate = 1;
    if (rate_dot) *rate_dot = 0;
    return t - gait_start() + gait_lead();  // the speed-up covers half its length of gait time
  }
  const double tau = std::max(0.0, t - turn_end()), x = M_PI * tau / up;
  if (rate) *rate = 0.5 * (1 - std::cos(x));
  if (rate_dot) *rate_dot = 0.5 * M_PI / up * std::sin(x);
  return 0.5 * tau - up / (2 * M_PI) * std::sin(x);
}

WornJoint::WornJoint(BvhMotion gait, const Quat& q_ref, double stand, double transition)
    : gait_(std::move(gait)), ref_(q_ref), clock_{stand, transition} {
  const Quat q1 = gait_.At(0).q_WS;
  r_ = ToRotationVector(Conj(q_ref) * (Dot(q_ref, q1) < 0 ? -1.0 * q1 : q1));
}

MotionState WornJoint::At(double t) const {
  if (t < clock_.turn_end()) {  // standing, then turning in place where the gait begins
    double rate = 0;
    const double u = clock_.Turn(t, &rate);
    return {Normalized(ref_ * FromRotationVector(u * r_)), rate * r_, {}, gait_.At(0).p_W};
  }
  // The gait at its gait time g(t): rates scale by g', the acceleration is g'^2 a + g'' v.
  double rate = 1, rate_dot = 0;
  const double g = clock_.GaitTime(t, &rate, &rate_dot);
  const MotionState m = gait_.At(g);
  if (rate == 1 && rate_dot == 0) return m;
  const double h = 1e-3;
  const Vec3 v = g >= h ? (1.0 / (2 * h)) * (gait_.At(g + h).p_W - gait_.At(g - h).p_W) : (1.0 / h) * (gait_.At(g + h).p_W - m.p_W);
  return {m.q_WS, rate * m.w_S, rate * rate * m.a_W + rate_dot * v, m.p_W};
}

MotionState MountedMotion::At(double t) const {
  const MotionState f = frame_->At(t);
  return {Normalized(f.q_WS * mount_), RotateInverse(mount_, f.w_S), f.a_W, f.p_W};
}

double ClipStature(const BvhClip& clip) {
  const auto rest = ForwardKinematics(clip, 0);
  const int head = clip.Find(CmuOutboardJoint(Segment::kHead));
  const int lt = clip.Find(CmuOutboardJoint(Segment::kLeftFoot)), rt = clip.Find(CmuOutboardJoint(Segment::kRightFoot));
  if (head < 0 || lt < 0 || rt < 0) throw std::runtime_error("ClipStature: not a CMU skeleton");
  return std::max(rest[static_cast<size_t>(lt)].p_W.z, rest[static_cast<size_t>(rt)].p_W.z) - rest[static_cast<size_t>(head)].p_W.z;
}

double ClipStanceHeight(const BvhClip& clip, const CmuFit& fit, int first, int end) {
  const body::BodyModel body(fit.dims);
  std::vector<double> lowest;
  first = std::max(first, 0);
  end = std::min(end, static_cast<int>(clip.frames.size()));
  for (int f = first; f < end; ++f) {
    double h = 1e9;
    for (const Vec3& v : ClipContactPoints(clip, fit, body, f)) h = std::min(h, -v.z);
    lowest.push_back(h);
  }
  if (lowest.empty()) throw std::invalid_argument("ClipStanceHeight: no frames");
  std::sort(lowest.begin(), lowest.end());
  return lowest[static_cast<size_t>(0.3 * static_cast<double>(lowest.size() - 1))];
}

std::vector<Vec3> ClipStanceSlide(const BvhClip& clip, const CmuFit& fit, int first, int frames, double floor_height) {
  const int n = static_cast<int>(clip.frames.size());
  if (first < 1 || frames < 1 || first + frames + 1 >= n) throw std::invalid_argument("ClipStanceSlide: frames out of the clip");
  const body::BodyModel body(fit.dims);
  auto points = [&](int f) { return ClipContactPoints(clip, fit, body, f); };
  constexpr double kGround = 0.02;  // m above the floor: on the ground
  constexpr double kSpread = 0.005;  // m: a point this much above the lowest weighs e^-1 as much
  constexpr double kMoving = 0.5;   // m/s: a point this fast is not on the ground
  constexpr double kSlow = 0.03;    // m/s: a point this fast weighs half as much as a still one
  std::vector<Vec3> slide(static_cast<size_t>(frames) + 1, Vec3{0, 0, 0});
  std::vector<double> height(static_cast<size_t>(frames) + 1, NAN);  // the contact's, above the floor
  auto cur = points(first);
  for (int k = 0; k <= frames; ++k) {
    const auto next = points(first + k + 1);
    // Frame k's ground contact: its contact points within kGround of the floor, weighted towards
    // the lowest and the slowest; the slide over k -> k+1 is their horizontal displacement.
    double low = 1e9;
    for (const Vec3& v : cur) low = std::min(low, -v.z - floor_height);
    Vec3 step{0, 0, 0};
    double wsum = 0, hsum = 0;
    for (size_t c = 0; c < cur.size(); ++c) {
      const double h = -cur[c].z - floor_height;
      if (h > kGround) continue;
      const Vec3 d = next[c] - cur[c];
      const double sp2 = (d.x * d.x + d.y * d.y) / (clip.frame_time * clip.frame_time);
      if (sp2 > kMoving * kMoving) continue;  // a heel landing or a toe leaving: not standing yet
      const double w = std::exp(-(h - low) / kSpread) / (1 + sp2 / (kSlow * kSlow));
      step = step + w * Vec3{d.x, d.y, 0};
      hsum += w * h;
      wsum += w;
    }
    if (wsum > 0) height[static_cast<size_t>(k)] = hsum / wsum;
    if (k < frames)
      slide[static_cast<size_t>(k) + 1] = slide[static_cast<size_t>(k)] + (wsum > 0 ? (1.0 / wsum) * step : Vec3{0, 0, 0});
    cur = next;
  }
  // The vertical: the contact exactly on the floor (the root lowered by its height); frames with
  // no contact (a run's flight) take the value between the contacts around them (the cycle wraps).
  std::vector<int> known;
  for (int k = 0; k <= frames; ++k)
    if (std::isfinite(height[static_cast<size_t>(k)])) known.push_back(k);
  if (known.empty()) return slide;  // never on the ground: only the floor's mean (ClipStanceHeight)
  for (int k = 0; k <= frames; ++k) {
    double h = height[static_cast<size_t>(k)];
    if (!std::isfinite(h)) {
      const auto after = std::upper_bound(known.begin(), known.end(), k);
      const int b = after == known.end() ? known.front() + frames : *after;
      const int a = after == known.begin() ? known.back() - frames : *(after - 1);
      const double ha = height[static_cast<size_t>((a % frames + frames) % frames)];
      const double hb = height[static_cast<size_t>(b % frames)];
      h = ha + (hb - ha) * static_cast<double>(k - a) / static_cast<double>(b - a);
    }
    slide[static_cast<size_t>(k)].z = -h;
  }
  return slide;
}

CmuFit FitCmuSkeleton(const BvhClip& clip, int frame) {
  if (frame < 0 || frame >= static_cast<int>(clip.frames.size())) throw std::runtime_error("FitCmuSkeleton: no such frame");
  const auto pose = ForwardKinematics(clip, frame);
  CmuFit f;
  f.dims = body::BodyDimensions::FromHeight(1.75);
  // Each segment turns with one CMU joint (its frame gives the truth); its length spans the whole
  // chain it replaces, so that the 15-segment body keeps the clip's proportions and stature: the
  // chest runs from Spine (not Spine1) to Neck1, the head from Neck1 (not Head) to the head's end,
  // and the hip joints sit hip_drop below the root (the Hips joint) as in the clip.
  std::array<int, kNumSegments> start{};
  for (int i = 0; i < kNumSegments; ++i) {
    const Segment s = static_cast<Segment>(i);
    f.joint[i] = clip.Find(CmuJointForSegment(s));
    f.outboard[i] = clip.Find(CmuOutboardJoint(s));
    if (f.joint[i] < 0 || f.outboard[i] < 0)
      throw std::runtime_error("not a CMU skeleton (no joint " + CmuJointForSegment(s) + " or " + CmuOutboardJoint(s) + ")");
    start[i] = f.joint[i];
  }
  const int spine = clip.Find("Spine"), neck1 = clip.Find("Neck1");
  if (spine < 0 || neck1 < 0) throw std::runtime_error("not a CMU skeleton (no joint Spine or Neck1)");
  start[static_cast<int>(Segment::kChest)] = spine;
  start[static_cast<int>(Segment::kHead)] = neck1;
  for (int i = 0; i < kNumSegments; ++i) f.dims.length[i] = Norm(pose[f.outboard[i]].p_W - pose[start[i]].p_W);
  const auto J = [&](Segment s) { return pose[f.joint[static_cast<int>(s)]].p_W; };
  f.dims.hip_half_width = 0.5 * Norm(J(Segment::kLeftThigh) - J(Segment::kRightThigh));
  f.dims.shoulder_half_width = 0.5 * Norm(J(Segment::kLeftUpperArm) - J(Segment::kRightUpperArm));
  // The ankle's height above the sole: the clip's ankle over its toe base (the foot's outboard
  // joint, on the sole when the foot is flat) in its rest pose (frame 0, the T-pose ClipStature
  // measures), both feet's mean, within the foot's length.
  {
    const auto rest = ForwardKinematics(clip, 0);
    const int lf = static_cast<int>(Segment::kLeftFoot), rf = static_cast<int>(Segment::kRightFoot);
    const double drop = 0.5 * ((rest[f.outboard[lf]].p_W.z - rest[f.joint[lf]].p_W.z) + (rest[f.outboard[rf]].p_W.z - rest[f.joint[rf]].p_W.z));
    f.dims.foot_drop = std::clamp(drop, 0.0, 0.9 * f.dims.length[lf]);
  }
  const body::BodyModel body(f.dims);
  for (int i = 0; i < kNumSegments; ++i) {
    const Vec3 bone_W = pose[f.outboard[i]].p_W - pose[start[i]].p_W;
    const Quat& q_WJ = pose[f.joint[i]].q_WJ;
    const Vec3 bone_J = RotateInverse(q_WJ, bone_W);
    f.A[i] = FromTwoVectors(Normalized(body.Bone(static_cast<Segment>(i))), Normalized(bone_J));
    f.mid_J[i] = RotateInverse(q_WJ, 0.5 * (pose[f.outboard[i]].p_W + pose[start[i]].p_W) - pose[f.joint[i]].p_W);
  }
  // The hip joints below the root, along the pelvis segment's down axis.
  const int pelvis = static_cast<int>(Segment::kPelvis);
  const Vec3 down_W = Rotate(pose[f.joint[pelvis]].q_WJ * f.A[pelvis], Vec3{0, 0, 1});
  const Vec3 hips_mid = 0.5 * (J(Segment::kLeftThigh) + J(Segment::kRightThigh));
  f.dims.hip_drop = std::max(0.0, Dot(hips_mid - pose[f.joint[pelvis]].p_W, down_W));
  return f;
}

GaitCycle FindGaitCycle(const BvhClip& clip, double min_s, double max_s) {
  const int n = static_cast<int>(clip.frames.size());
  const int pmin = std::max(2, static_cast<int>(std::ceil(min_s / clip.frame_time)));
  const int pmax = static_cast<int>(std::floor(max_s / clip.frame_time));
  if (!(min_s > 0) || pmax < pmin) throw std::invalid_argument("FindGaitCycle: want 0 < min_s <= max_s");
  if (n < pmin + 3) throw std::invalid_argument("FindGaitCycle: the clip is shorter than one cycle");
  std::vector<int> rotating;
  for (int j = 0; j < static_cast<int>(clip.joints.size()); ++j)
    for (int code : clip.joints[j].channels)
      if (code >= 3) {
        rotating.push_back(j);
        break;
      }
  // Local rotations of every rotating joint at every frame (frame 0 of CMU clips is a T-pose: skipped).
  std::vector<std::vector<Quat>> q(rotating.size(), std::vector<Quat>(n));
  for (size_t r = 0; r < rotating.size(); ++r)
    for (int f = 0; f < n; ++f) q[r][f] = LocalRotation(clip, rotating[r], f);
  GaitCycle best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int p = pmin; p <= std::min(pmax, n - 3); ++p)
    for (int f = 1; f + p + 1 < n; ++f) {
      double pose = 0, rate = 0;
      for (size_t r = 0; r < rotating.size(); ++r) {
        pose += AngleBetween(q[r][f], q[r][f + p]);
        const Quat a = Conj(q[r][f]) * q[r][f + 1], b = Conj(q[r][f + p]) * q[r][f + p + 1];
        rate += AngleBetween(a, b) / clip.frame_time;
      }
      pose /= rotating.size();
      rate /= rotating.size();
      const double cost = pose + 0.1 * rate;  // 0.1 s: a rate error of 10 deg/s weighs like 1 deg of pose
      if (cost < best_cost) {
        best_cost = cost;
        best = {f, p, pose * 180 / M_PI};
      }
    }
  if (best.frames == 0) throw std::invalid_argument("FindGaitCycle: the clip is shorter than one cycle");
  return best;
}

void WearerScript::Validate() const {
  auto bad = [](const char* k, const char* why) { throw std::invalid_argument(std::string(k) + ": " + why); };
  if (!IsFinite(start_W)) bad("start", "not finite");
  if (!std::isfinite(heading)) bad("heading", "not finite");
  if (!std::isfinite(turn_radius) || (turn_radius != 0 && std::abs(turn_radius) < 1)) bad("turn_radius", "want 0 (straight) or |r| >= 1 m");
  if (!(stand_s >= 0 && stand_s < 1e6)) bad("stand", "want >= 0 s");
  if (!(transition_s >= 0.2 && transition_s < 1e3)) bad("transition", "want 0.2..1000 s");
  if (!(gait_s >= 1 && gait_s <= 86400)) bad("gait_seconds", "want 1..86400 s");
}

SimulatedWearer::SimulatedWearer(const BvhClip& clip, const WearerScript& script, double cycle_min_s, double cycle_max_s)
    : script_(script), clock_{script.stand_s, script.transition_s}, fit_(FitCmuSkeleton(clip)),
      cycle_(FindGaitCycle(clip, cycle_min_s, cycle_max_s)) {
  script_.Validate();
  standing_ = script_.standing.Pose();
  const int first = cycle_.first, P = cycle_.frames;
  // The ground: the clip's feet stand a little above its floor (ClipStanceHeight); the gait is
  // lowered by that much so that they stand on the site's ground. And its standing feet slide
  // (ClipStanceSlide): the root's path is moved back by the slide so that they stand still.
  const double ground_shift = ClipStanceHeight(clip, fit_, first, first + P);
  // The cycle as it is played (every rotation channel made exactly periodic: the ends' mismatch
  // spread over the cycle; frames k = -1 .. P + 1), in which the slide is measured.
  auto periodic = [&](int k, int i, int code) {
    const auto& a0 = clip.frames[first];
    const auto& aP = clip.frames[first + P];
    const double drift = code >= 3 ? WrapDeg(aP[i] - a0[i]) : aP[i] - a0[i];
    return clip.frames[first + k][i] - static_cast<double>(k) / P * drift;
  };
  BvhClip played;
  played.joints = clip.joints;
  played.frame_time = clip.frame_time;
  played.num_channels = clip.num_channels;
  for (int k = -1; k <= P + 1; ++k) {
    std::vector<double> f = clip.frames[first + k];
    for (size_t j = 0; j < clip.joints.size(); ++j)
      for (size_t c = 0; c < clip.joints[j].channels.size(); ++c) {
        const int code = clip.joints[j].channels[c];
        const int i = clip.joints[j].first_channel + static_cast<int>(c);
        if (!(j == 0 && code < 3)) f[i] = periodic(k, i, code);
      }
    played.frames.push_back(std::move(f));
  }
  const std::vector<Vec3> slide = ClipStanceSlide(played, fit_, 1, P, ground_shift);
  auto root_at = [&](int k) { return RootPosition(clip, first + k) - slide[static_cast<size_t>(k)]; };
  const Vec3 p0 = root_at(0), p1 = root_at(P);
  const Vec3 d{p1.x - p0.x, p1.y - p0.y, 0};
  const double D = Norm(d);
  if (!(D > 0.05)) throw std::invalid_argument("SimulatedWearer: the clip's cycle does not travel (not a walk or a run)");
  const double psi_d = std::atan2(d.y, d.x);
  speed_ = D / (P * clip.frame_time);
  clip_stature_ = ClipStature(clip);

  // The gait clip: the source's joints; the root gets a steering rotation about the vertical
  // (a clip Y rotation) before its own rotation channels.
  gait_.joints = clip.joints;
  gait_.frame_time = clip.frame_time;
  {
    BvhJoint& root = gait_.joints[0];
    std::vector<int> ch{0, 1, 2, 4};
    for (int code : clip.joints[0].channels)
      if (code >= 3) ch.push_back(code);
    root.channels = ch;
    int next = 0;
    for (auto& j : gait_.joints) {
      j.first_channel = next;
      next += static_cast<int>(j.channels.size());
    }
    gait_.num_channels = next;
  }
  const long frames = static_cast<long>(std::ceil(script_.gait_s / clip.frame_time)) + 1;
  gait_.frames.assign(static_cast<size_t>(frames), std::vector<double>(gait_.num_channels, 0.0));
  // The gait begins where a foot stands flat and still (the turn into its first pose and the
  // speed-up from rest start from a standing foot, as people start walking; a run's first frame
  // may be in flight): the cycle's frame k0 where the slower foot's heel and toe are both on the
  // floor and move least.
  int k0 = 0;
  {
    const body::BodyModel body(fit_.dims);
    auto points = [&](int k) { return ClipContactPoints(played, fit_, body, k + 1, -1.0 * slide[static_cast<size_t>(k)]); };
    double best = std::numeric_limits<double>::infinity();
    auto prev = points(0), cur = points(1);
    for (int k = 1; k < P; ++k) {
      const auto next = points(k + 1);
      for (int foot = 0; foot < 2; ++foot) {
        double worst = 0;
        bool down = true;
        for (int c = 2 * foot; c < 2 * foot + 2; ++c) {
          down = down && -cur[c].z - ground_shift < 0.02;
          const Vec3 v = next[c] - prev[c];
          worst = std::max(worst, std::hypot(v.x, v.y) / (2 * clip.frame_time));
        }
        if (down && worst < best) best = worst, k0 = k;
      }
      prev = cur;
      cur = next;
    }
  }
  const Quat q_NC = ClipToNed();
  const Vec3 o0 = root_at(k0) - p0;
  const double s0 = -(std::cos(psi_d) * o0.x + std::sin(psi_d) * o0.y);  // the gait's first frame over the start
  for (long n = 0; n < frames; ++n) {
    const long m = (n + k0) / P;
    const int k = static_cast<int>((n + k0) % P);
    const double u = static_cast<double>(k) / P;
    auto& out = gait_.frames[static_cast<size_t>(n)];
    for (size_t j = 0; j < clip.joints.size(); ++j) {
      const BvhJoint& sj = clip.joints[j];
      const BvhJoint& gj = gait_.joints[j];
      int gc = gj.first_channel + (j == 0 ? 4 : 0);  // the root's own rotations follow the steering channel
      for (size_t c = 0; c < sj.channels.size(); ++c) {
        const int code = sj.channels[c];
        if (j == 0 && code < 3) continue;  // the root's position: below
        out[gc++] = periodic(k, sj.first_channel + static_cast<int>(c), code);
      }
    }
    // The root along the path: along-track and cross-track offsets of the cycle, repeated.
    const Vec3 pk = root_at(k);
    const Vec3 o = pk - p0 + static_cast<double>(m) * d;
    const double along = std::cos(psi_d) * o.x + std::sin(psi_d) * o.y;
    const double cross = -std::sin(psi_d) * o.x + std::cos(psi_d) * o.y;
    const double z = pk.z - u * (p1.z - p0.z);
    const double s = s0 + along;
    const Vec3 h = PathPoint(s, cross);
    const Vec3 p_NED{h.x, h.y, script_.start_W.z + z + ground_shift};
    const Vec3 p_clip = (1.0 / kUnit) * RotateInverse(q_NC, p_NED);
    out[0] = p_clip.x;
    out[1] = p_clip.y;
    out[2] = p_clip.z;
    out[3] = -(PathHeading(s) - psi_d) * 180.0 / M_PI;  // a heading turn about down = a clip-Y turn the other way
  }
  root0_ = ForwardKinematics(gait_, 0)[0].p_W;
  // Standing (script_.standing), the soles on the ground.
  {
    const body::BodyModel body(fit_.dims);
    const body::SegmentArray q = Truth(0);
    double low = -1e9;
    for (const Vec3& v : body::ContactPoints(body, q, body.Forward(q, {0, 0, 0}))) low = std::max(low, v.z);
    stand_root_z_ = script_.start_W.z - low;
  }
}

Vec3 SimulatedWearer::PathPoint(double s, double lateral) const {
  const double h0 = script_.heading, R = script_.turn_radius;
  const Vec3 st{script_.start_W.x, script_.start_W.y, 0};
  auto right = [](double psi) { return Vec3{-std::sin(psi), std::cos(psi), 0}; };
  if (R == 0) return st + s * Vec3{std::cos(h0), std::sin(h0), 0} + lateral * right(h0);
  const Vec3 centre = st + R * right(h0);
  return centre - (R - lateral) * right(PathHeading(s));
}

double SimulatedWearer::PathHeading(double s) const {
  return script_.heading + (script_.turn_radius != 0 ? s / script_.turn_radius : 0.0);
}

int SimulatedWearer::GaitFrame(double t, double* w) const {
  // As BvhMotion plays it: forwards, then backwards after the end.
  const double dur = gait_.duration();
  double tau = std::fmod(clock_.GaitTime(t), 2 * dur);
  if (tau > dur) tau = 2 * dur - tau;
  const size_t f = std::min(static_cast<size_t>(tau / gait_.frame_time), gait_.frames.size() - 2);
  *w = std::clamp(tau / gait_.frame_time - static_cast<double>(f), 0.0, 1.0);
  return static_cast<int>(f);
}

Quat SimulatedWearer::ReferenceJoint(int segment) const {
  return FromAxisAngle({0, 0, 1}, script_.heading) * standing_[segment] * Conj(fit_.A[segment]);
}

std::unique_ptr<Motion> SimulatedWearer::JointMotion(int joint, Vec3 point_J) const {
  if (joint < 0 || joint >= static_cast<int>(gait_.joints.size())) throw std::invalid_argument("JointMotion: no such joint");
  std::vector<Quat> q(gait_.frames.size());
  std::vector<Vec3> p(gait_.frames.size());
  for (size_t f = 0; f < gait_.frames.size(); ++f) {
    const auto pose = ForwardKinematics(gait_, static_cast<int>(f));
    q[f] = pose[joint].q_WJ;
    p[f] = pose[joint].p_W + Rotate(q[f], point_J);
  }
  BvhMotion gait(std::move(q), std::move(p), gait_.frame_time);
  // The reference pose of the joint: its segment's, or (a joint of no segment) the gait's first frame.
  Quat ref = gait.At(0).q_WS;
  for (int i = 0; i < kNumSegments; ++i)
    if (fit_.joint[i] == joint) ref = ReferenceJoint(i);
  return std::make_unique<WornJoint>(std::move(gait), ref, script_.stand_s, script_.transition_s);
}

std::unique_ptr<Motion> SimulatedWearer::SensorMotion(Segment s, const Quat& mount) const {
  const int i = static_cast<int>(s);
  return std::make_unique<MountedMotion>(JointMotion(fit_.joint[i], fit_.mid_J[i]), Normalized(fit_.A[i] * mount));
}

body::SegmentArray SimulatedWearer::Truth(double t) const {
  body::SegmentArray out;
  if (t < clock_.turn_end()) {
    const double u = clock_.Turn(t);
    const auto pose0 = u > 0 ? ForwardKinematics(gait_, 0) : std::vector<JointPose>{};
    for (int i = 0; i < kNumSegments; ++i) {
      const Quat ref = ReferenceJoint(i);
      Quat q = ref;
      if (u > 0) {
        const Quat q1 = pose0[fit_.joint[i]].q_WJ;
        q = Normalized(ref * FromRotationVector(u * ToRotationVector(Conj(ref) * (Dot(ref, q1) < 0 ? -1.0 * q1 : q1))));
      }
      out[i] = Normalized(q * fit_.A[i]);
    }
    return out;
  }
  double w;
  const int f = GaitFrame(t, &w);
  const auto a = ForwardKinematics(gait_, f), b = ForwardKinematics(gait_, f + 1);
  for (int i = 0; i < kNumSegments; ++i) {
    const Quat qa = a[fit_.joint[i]].q_WJ;
    Quat qb = b[fit_.joint[i]].q_WJ;
    if (Dot(qa, qb) < 0) qb = -1.0 * qb;
    out[i] = Normalized(Slerp(qa, qb, w) * fit_.A[i]);
  }
  return out;
}

Quat SimulatedWearer::SegmentTruth(Segment s, double t) const { return Truth(t)[static_cast<int>(s)]; }

Vec3 SimulatedWearer::Root(double t) const {
  if (t < clock_.turn_end()) {  // over the start; in the turn the hips settle where the gait has them
    const double u = clock_.Turn(t);
    return {script_.start_W.x + u * (root0_.x - script_.start_W.x), script_.start_W.y + u * (root0_.y - script_.start_W.y),
            stand_root_z_ + u * (root0_.z - stand_root_z_)};
  }
  double w;
  const int f = GaitFrame(t, &w);
  const Vec3 a = RootPosition(gait_, f), b = RootPosition(gait_, f + 1);
  return (1 - w) * a + w * b;
}

Vec3 SimulatedWearer::RootVelocity(double t) const {
  const double h = 0.02;
  return (1.0 / (2 * h)) * (Root(t + h) - Root(t - h));
}

}  // namespace mocap::simulation

#include <sstream>

#include "mocap/common/key_value.h"

namespace mocap::simulation {
using namespace mocap::sensor;

namespace {
Vec3 ParseTriple(const std::string& v, const std::string& what) {
  std::istringstream in(v);
  Vec3 p;
  std::string extra;
  if (!(in >> p.x >> p.y >> p.z) || (in >> extra) || !IsFinite(p))
    throw std::invalid_argument(what + ": want 'N E D' in metres, got '" + v + "'");
  return p;
}
}  // namespace

bool WearerSimSpec::Set(const std::string& key, const std::string& v, const std::string& what) {
  if (key == "gait") gait = v;
  else if (key == "start") script.start_W = ParseTriple(v, what);
  else if (key == "heading") script.heading = ParseDouble(v, what) * M_PI / 180.0;
  else if (key == "turn_radius") script.turn_radius = ParseDouble(v, what);
  else if (key == "stand") script.stand_s = ParseDouble(v, what);
  else if (key == "transition") script.transition_s = ParseDouble(v, what);
  else if (key == "gait_seconds") script.gait_s = ParseDouble(v, what);
  else if (key == "epoch") epoch_utime = ParseLong(v, what);
  else if (key == "standing") {
    try {
      script.standing = body::StandingPosture::Parse(v);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(what + ": " + e.what());
    }
  } else return false;
  return true;
}

void WearerSimSpec::Validate() const {
  if (gait.empty()) throw std::invalid_argument("sim.gait: want walk, run or a BVH file");
  if (epoch_utime < 0) throw std::invalid_argument("sim.epoch: want microseconds since the Unix epoch, or 0");
  try {
    script.Validate();  // names the field as its sim.* key without the prefix
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("sim.") + e.what());
  }
}

std::string WearerSimSpec::Dump() const {
  std::ostringstream o;
  o << "sim.gait = " << gait << "\nsim.start = " << script.start_W.x << " " << script.start_W.y << " " << script.start_W.z
    << "\nsim.heading = " << script.heading * 180.0 / M_PI << "\nsim.turn_radius = " << script.turn_radius
    << "\nsim.stand = " << script.stand_s << "\nsim.transition = " << script.transition_s
    << "\nsim.gait_seconds = " << script.gait_s << "\nsim.epoch = " << epoch_utime << "\nsim.standing = "
    << script.standing.ToString() << "\n";
  return o.str();
}

std::string WearerSimSpec::KeysHelp() {
  return "  sim.gait              walk | run (bundled CMU 02_01 / 09_01) | a CMU-skeleton BVH file of a walk or run (default walk)\n"
         "  sim.start             'N E D': where the wearer stands, site frame, m (default 0 0 0)\n"
         "  sim.heading           facing direction at the start and of the path, deg from north (default 0)\n"
         "  sim.turn_radius       path: 0 = straight, > 0 circles turning right, < 0 left, m (|r| >= 1) (default 0)\n"
         "  sim.stand             s standing before moving off (default 5)\n"
         "  sim.standing          the posture stood in: neutral (hips 3, knees 5, ankles 2, elbows 10 deg flexed,\n"
         "                        as mocap-fusiond's capture_posture assumes) | zero (the paper's reference pose) |\n"
         "                        'hip knee ankle elbow' flexion, deg (default neutral)\n"
         "  sim.transition        s moving into the gait, speeding up from rest (default 2)\n"
         "  sim.gait_seconds      s of gait synthesised; after that it plays backwards (default 120)\n"
         "  sim.epoch             t = 0 of the wearer's script, us since the Unix epoch; the same value for\n"
         "                        every process of a wearer keeps them in step; 0 = this process's start (default 0)\n";
}

std::string WearerSimSpec::ClipFile(const std::string& data_dir) const {
  if (gait == "walk") return data_dir + "/bvh/02_01.bvh";
  if (gait == "run") return data_dir + "/bvh/09_01.bvh";
  return gait;
}

}  // namespace mocap::simulation
