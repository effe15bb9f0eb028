#include "mocap/fusion/body_root.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace mocap::fusion {
namespace {
constexpr double kGap = 0.5;           // s between instants that restarts the contacts and velocities
constexpr double kFastestPull = 0.05;  // a large error is pulled out at most 20x faster
constexpr double kPayTau = 0.1;       // s: an owed correction is paid over this when it may be
constexpr double kMaxPaySpeed = 0.6;   // m/s: at most this fast
constexpr double kPayAccel = 20;       // m/s^2: the paying speed changes by at most this
constexpr double kReplaceDistance = 1.0;  // m: an error beyond this (and 4 sigma) ...
constexpr double kReplaceAfter = 2.0;     // s: ... for this long places the wearer again
constexpr double kPullTau = 1.0;       // s: the drift correction's rate is smoothed over this
constexpr double kMaxFlight = 0.35;    // s: longer than a running flight (~0.1-0.2 s)
constexpr double kVelocityTau = 0.1;  // s: the root's velocity is smoothed over this ...
// ... and its vertical part over this: the legs' kinematics at the end of a stance (a runner's
// push-off) carry the leg's orientation errors times its rotation (a 2-3 deg pitch error at
// 5 rad/s: 0.2 m/s, 3 cm over a flight), the trunk's accelerometer does not. In mocap-demo the
// runner's landing feet 4.3 -> 1.1 cm off the ground (p95), vertical root error 2.6 -> 0.9 cm.
constexpr double kVerticalVelocityTau = 0.3;
}  // namespace

void BodyRootParams::Validate() const {
  auto bad = [](const char* key, const char* why) { throw std::invalid_argument(std::string(key) + ": " + why); };
  if (!(contact_speed > 0)) bad("root.contact_speed", "must be > 0 m/s");
  if (!(release_speed > contact_speed)) bad("root.release_speed", "must be > root.contact_speed");
  if (!(still_speed > 0 && still_speed <= contact_speed)) bad("root.still_speed", "must be in (0, root.contact_speed] m/s");
  if (!(rise_speed >= 0 && rise_speed <= 10)) bad("root.rise_speed", "must be in [0, 10] m/s (0 = off)");
  if (!(ramp_time > 0 && ramp_time <= 0.5)) bad("root.ramp_time", "must be in (0, 0.5] s");
  if (!(contact_height > 0 && contact_height < 1)) bad("root.contact_height", "must be in (0, 1) m");
  if (!(velocity_window > 0 && velocity_window <= 0.1)) bad("root.velocity_window", "must be in (0, 0.1] s");
  if (!(flight_force >= 0 && flight_force < 1)) bad("root.flight_force", "must be in [0, 1) g");
  if (!(landing_force > flight_force && landing_force <= 1.5)) bad("root.landing_force", "must be in (root.flight_force, 1.5] g");
  if (!(ground_time_constant > 0)) bad("root.ground_time_constant", "must be > 0 s");
  if (!(fix_time_constant > 0)) bad("root.fix_time_constant", "must be > 0 s");
  if (!(ground_fix_time_constant > 0)) bad("root.ground_fix_time_constant", "must be > 0 s");
  if (!std::isfinite(ground_z)) bad("root.ground", "must be a finite height");
}

BodyRoot::BodyRoot(const body::BodyModel& body, const BodyRootParams& p) : body_(body), p_(p) {
  p_.Validate();
  ground_z_ = p_.ground_z;
}

void BodyRoot::Reset() {
  ring_n_ = ring_next_ = 0;
  w_.fill(0);
  contact_.fill(false);
  v_ = {0, 0, 0};
  t_ = -1;
  started_ = flight_ = false;
  airborne_ = 0;
  const bool known = out_.known;
  const Vec3 root = root_;
  out_ = Out{};
  out_.known = known;
  out_.p_W_root = root;
}

void BodyRoot::Forget() {
  Reset();
  out_ = Out{};
  root_ = {0, 0, 0};
  pull_ = pull_target_ = owed_ = pay_v_ = {0, 0, 0};
  far_since_ = -1;
}

void BodyRoot::AddGroundFix(int64_t t_us, double fix_root_z) {
  if (!p_.ground_from_fixes || !std::isfinite(fix_root_z) || !started_) return;
  // The ground below the fix's root: the root stands (ground_z - root_z) above it now.
  const double g = fix_root_z + (ground_z_ - root_.z);
  ++ground_fixes_;
  double k = 1.0 / static_cast<double>(ground_fixes_);
  if (ground_fix_t_ >= 0) k = std::max(k, std::min(1.0, 1e-6 * static_cast<double>(t_us - ground_fix_t_) / p_.ground_fix_time_constant));
  ground_fix_t_ = t_us;
  ground_z_ += k * (g - ground_z_);
}

BodyRoot::Out BodyRoot::Update(int64_t t, const body::SegmentArray& q, const body::Joints& rel, Vec3 a_pelvis, Vec3 target,
                               double target_sigma) {
  if (started_ && t <= t_) return out_;
  const std::array<Vec3, body::kContactPoints> pts = body::ContactPoints(body_, q, rel);
  if (started_ && 1e-6 * static_cast<double>(t - t_) > kGap) Reset();
  const bool first = !started_;
  const double dt = first ? 0.0 : 1e-6 * static_cast<double>(t - t_);
  // A new ground (from the fixes) moves the root and the anchors with it: a change of the frame,
  // not motion (as motion it entered the root's velocity, the points seemed to rise or sink, and
  // with rise_speed the root flew off).
  if (started_ && ground_z_ != ground_applied_) {
    const double d = ground_z_ - ground_applied_;
    root_.z += d;
    for (Vec3& a : anchor_) a.z += d;
  }
  ground_applied_ = ground_z_;
  if (first) {
    // Standing at the start: over the site origin (or where the root was), the lowest point on
    // the ground.
    double lowest = -1e9;
    for (const Vec3& r : pts) lowest = std::max(lowest, r.z);
    root_ = {out_.known ? root_.x : 0.0, out_.known ? root_.y : 0.0, ground_z_ - lowest};
    v_ = {0, 0, 0};
  }
  // Each point's motion relative to the root: backward difference over the window.
  std::array<Vec3, body::kContactPoints> dr{};
  if (ring_n_ > 0) {
    int use = -1;
    for (int k = 0; k < ring_n_; ++k) {  // newest first: the newest at least a window old, else the oldest
      const int i = (ring_next_ - 1 - k + 2 * kRing) % kRing;
      use = i;
      if (1e-6 * static_cast<double>(t - ring_t_[i]) >= p_.velocity_window) break;
    }
    const double span = 1e-6 * static_cast<double>(t - ring_t_[use]);
    if (span > 0)
      for (int j = 0; j < body::kContactPoints; ++j) dr[j] = (pts[j] - ring_r_[use][j]) / span;
  }
  // The trunk's acceleration (its sensor's, measured): flight while it falls freely.
  const bool measured = IsFinite(a_pelvis);
  const Vec3 a = measured ? a_pelvis : Vec3{0, 0, 0};
  if (measured) {
    const double force = Norm(a - Vec3{0, 0, kGravity});  // specific force, m/s^2
    if (!flight_ && force < p_.flight_force * kGravity) flight_ = true;
    else if (flight_ && force > p_.landing_force * kGravity) flight_ = false;
  }
  // The root's velocity now, predicted from its velocity and the trunk's acceleration: the
  // reference a point's speed over the ground is measured against (the relative motion of two
  // feet tells nothing about which of them stands; the trunk's inertia does).
  const Vec3 v_pred = v_ + dt * a;
  const Vec3 predicted = root_ + dt * v_ + 0.5 * dt * dt * a;
  // The root the anchors give now with their weights so far.
  // Points count by weight^4: a point still slowing down (partial weight) hardly moves the root
  // or the reference the others are measured against.
  auto pull = [](double w) { return w * w * w * w; };
  double wsum = 0;
  Vec3 r0{0, 0, 0};
  for (int j = 0; j < body::kContactPoints; ++j) {
    wsum += pull(w_[j]);
    r0 += pull(w_[j]) * (anchor_[j] - pts[j]);
  }
  r0 = wsum > 0 ? r0 / wsum : predicted;
  int lowest = 0;  // the lowest point now (it may begin a contact at any height: the ground is an estimate)
  for (int j = 1; j < body::kContactPoints; ++j)
    if (pts[j].z > pts[lowest].z) lowest = j;
  // Contacts and weights: each point's speed over the ground (its motion relative to the root
  // plus the root's predicted velocity) and its height.
  std::array<double, body::kContactPoints> w{};
  std::array<bool, body::kContactPoints>& contact = contact_;
  for (int j = 0; j < body::kContactPoints; ++j) {
    const Vec3 u = first ? Vec3{0, 0, 0} : dr[j] + v_pred;
    const double h = ground_z_ - (r0.z + pts[j].z);
    // Contact with hysteresis: begins slower than contact_speed and below contact_height (or as
    // the lowest point), ends faster than release_speed; none in flight.
    const double speed = Norm(u);
    out_.speed[j] = speed;
    out_.height[j] = h;
    if (flight_) contact[j] = false;
    else if (!contact[j]) contact[j] = (first || speed < p_.contact_speed) && (h < p_.contact_height || j == lowest);
    else contact[j] = speed <= p_.release_speed;
    // The weight follows the contact over ramp_time (no step in the root when a contact begins
    // or ends), and within a contact the point's stillness: full below still_speed, falling to 0
    // at release_speed (a heel rising as the foot rolls off counts less and less).
    double target = contact[j] ? std::clamp((p_.release_speed - speed) / (p_.release_speed - p_.still_speed), 0.0, 1.0) : 0.0;
    // A point that rises over the ground is leaving it (a toe at push-off, slower than
    // release_speed for most of its rise): full weight below rise_speed / 2 upwards, none above
    // rise_speed. Held by its weight it dragged the root down and a runner's flight began too low.
    if (p_.rise_speed > 0 && contact[j])
      target *= std::clamp((p_.rise_speed + u.z) / (0.5 * p_.rise_speed), 0.0, 1.0);  // NED: rising is -z
    const double ramp = first ? 1.0 : dt / p_.ramp_time;
    w[j] = std::clamp(target, w_[j] - ramp, w_[j] + ramp);
  }
  // Nothing in contact and the trunk not falling freely: the slowest point that is slow enough
  // stands (or the lowest, and the root's velocity is its, after longer in the air than a flight
  // lasts: the velocity is lost).
  airborne_ += dt;
  if (std::any_of(contact.begin(), contact.end(), [](bool c) { return c; })) airborne_ = 0;
  else {
    int pick = -1;
    if (!flight_)
      for (int j = 0; j < body::kContactPoints; ++j)
        if (out_.speed[j] <= p_.release_speed && (pick < 0 || out_.speed[j] < out_.speed[pick])) pick = j;
    if (pick < 0 && airborne_ > kMaxFlight) {
      pick = lowest;
      v_ = -1.0 * dr[lowest];
    }
    if (pick >= 0) {
      contact[pick] = true;
      w[pick] = std::max(w[pick], std::min(1.0, first ? 1.0 : dt / p_.ramp_time));
    }
  }
  // Anchors: placed where a contact begins, slipping with a partial weight, settling onto the ground.
  const double settle = first ? 1.0 : std::min(1.0, dt / p_.ground_time_constant);
  double wn = 0;
  Vec3 root{0, 0, 0};
  for (int j = 0; j < body::kContactPoints; ++j) {
    if (w[j] <= 0) continue;
    const Vec3 here = r0 + pts[j];
    if (w_[j] <= 0) anchor_[j] = here;
    else anchor_[j] += (1 - w[j]) * (here - anchor_[j]);
    anchor_[j].z += settle * w[j] * (ground_z_ - anchor_[j].z);
    wn += pull(w[j]);
    root += pull(w[j]) * (anchor_[j] - pts[j]);
  }
  root = wn > 0 ? root / wn : predicted;
  // The root's velocity: the prediction, corrected towards the kinematics' (the anchors') over
  // kVelocityTau; with no point in contact the prediction alone (a flight).
  if (first) v_ = {0, 0, 0};
  else if (wn <= 0) v_ = v_pred;
  else {
    const Vec3 dv = (root - root_) / dt - v_pred;
    const double kh = std::min(1.0, dt / kVelocityTau), kz = std::min(1.0, dt / kVerticalVelocityTau);
    v_ = v_pred + Vec3{kh * dv.x, kh * dv.y, kz * dv.z};
  }
  // The position source: the first estimate places the wearer; later ones set the rate at which
  // the drift is pulled out (error / fix_time_constant), applied every posture until the next:
  // no step at the fix rate.
  if (std::isfinite(target.x) && std::isfinite(target.y)) {
    if (!out_.known) {
      const Vec3 c{target.x - root.x, target.y - root.y, 0};
      root += c;
      for (Vec3& a : anchor_) a += c;
      out_.known = true;
    }
    // An error the estimate's own uncertainty cannot explain (beyond 2 sigma) is pulled out
    // faster, as the square of how far beyond: the legs' kinematics do not drift metres in
    // seconds, so the body was moved another way (carried, a slip, a wrong contact).
    const Vec3 e{target.x - root.x, target.y - root.y, 0};
    const double sigma = std::isfinite(target_sigma) && target_sigma > 0 ? target_sigma : 1.0;
    // Far off for long (beyond what drift and the estimate's noise explain): placed again, as at
    // the first estimate (a step, counted: the body was moved in a way its legs do not show).
    if (Norm(e) > std::max(kReplaceDistance, 4 * sigma)) {
      if (far_since_ < 0) far_since_ = t;
      if (1e-6 * static_cast<double>(t - far_since_) >= kReplaceAfter) {
        root += e;
        for (Vec3& a : anchor_) a += e;
        owed_ = pull_ = pay_v_ = {0, 0, 0};
        ++out_.replacements;
        far_since_ = -1;
      }
    } else {
      far_since_ = -1;
    }
    const double r = 2 * sigma / std::max(Norm(e), 1e-9);
    pull_target_ = e / (p_.fix_time_constant * std::clamp(r * r, kFastestPull, 1.0));
  }
  if (out_.known) {
    // The rate itself changes smoothly (over kPullTau): an estimate that jumps does not jerk the
    // root. The correction is owed at that rate and paid where no standing foot shows it: in a
    // flight (no contact), or in double support (both feet share it: the new step lands a little
    // shorter or longer); standing on one foot it waits.
    pull_ += std::min(1.0, dt / kPullTau) * (pull_target_ - pull_);
    owed_ += dt * pull_;
    const double gate = wn <= 0 ? 1.0 : std::min(std::max(w[0], w[1]), std::max(w[2], w[3]));
    // The paying speed: what the gate allows, changed by at most kPayAccel (no jerk in the root).
    Vec3 want = (gate / kPayTau) * owed_;
    if (Norm(want) > kMaxPaySpeed) want = (kMaxPaySpeed / Norm(want)) * want;
    Vec3 dv = want - pay_v_;
    if (Norm(dv) > kPayAccel * dt) dv = (kPayAccel * dt / Norm(dv)) * dv;
    pay_v_ += dv;
    Vec3 c = dt * pay_v_;
    if (Norm(c) > Norm(owed_)) c = owed_;
    owed_ -= c;
    root += c;
    for (Vec3& a : anchor_) a += c;
  }
  root_ = root;
  w_ = w;
  t_ = t;
  started_ = true;
  ring_t_[ring_next_] = t;
  ring_r_[ring_next_] = pts;
  ring_next_ = (ring_next_ + 1) % kRing;
  ring_n_ = std::min(ring_n_ + 1, kRing);
  out_.p_W_root = root;
  out_.weight = w;
  out_.contact = contact_;
  out_.left_contact = contact_[0] || contact_[1];
  out_.right_contact = contact_[2] || contact_[3];
  out_.flight = flight_;
  out_.ground_z = ground_z_;
  return out_;
}

}  // namespace mocap::fusion
