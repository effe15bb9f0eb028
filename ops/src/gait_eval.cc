#include "mocap/ops/gait_eval.h"

#include "mocap/common/stats.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace mocap::ops {
namespace {

constexpr double kDeg = 180 / M_PI;

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Percentile(std::vector<double> v, double p) { return InterpolatedPercentile(std::move(v), p / 100); }

double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = std::min(a.size(), b.size());
  if (n < 3) return NAN;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) ma += a[i], mb += b[i];
  ma /= static_cast<double>(n), mb /= static_cast<double>(n);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : NAN;
}

LegGait Leg(const std::vector<double>& t, const std::vector<body::JointAngles>& knee,
            const std::vector<body::JointAngles>& hip, const GaitOptions& o) {
  LegGait g;
  if (t.empty()) return g;
  std::vector<double> flex;
  for (const auto& k : knee) flex.push_back(k.flexion);
  g.knee_min = *std::min_element(flex.begin(), flex.end());
  g.knee_min_p1 = Percentile(flex, 1);
  // Swings: excursions above swing_on until below swing_off; the peak of each.
  std::vector<double> peaks;
  std::vector<size_t> peak_i;
  bool in = false;
  size_t start = 0, best = 0;
  for (size_t i = 0; i < flex.size(); ++i) {
    if (!in && flex[i] > o.swing_on_deg) {
      in = true;
      start = best = i;
    } else if (in) {
      if (flex[i] > flex[best]) best = i;
      if (flex[i] < o.swing_off_deg || i + 1 == flex.size()) {
        in = false;
        if (t[i] - t[start] >= o.min_swing_s && flex[i] < o.swing_off_deg) {
          peaks.push_back(flex[best]);
          peak_i.push_back(best);
          g.swing_peak_t.push_back(t[best]);
        }
      }
    }
  }
  g.swings = static_cast<int>(peaks.size());
  if (!peaks.empty()) {
    g.knee_peak_median = Median(peaks);
    g.knee_peak_min = *std::min_element(peaks.begin(), peaks.end());
    g.knee_peak_max = *std::max_element(peaks.begin(), peaks.end());
  }
  // Strides: from one swing peak to the next; the hip's extremes within each.
  std::vector<double> hmax, hmin, hrange;
  for (size_t k = 0; k + 1 < peak_i.size(); ++k) {
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = peak_i[k]; i <= peak_i[k + 1]; ++i) {
      lo = std::min(lo, hip[i].flexion);
      hi = std::max(hi, hip[i].flexion);
    }
    hmax.push_back(hi);
    hmin.push_back(lo);
    hrange.push_back(hi - lo);
  }
  g.hip_flexion_max_median = Median(hmax);
  g.hip_extension_max_median = Median(hmin);
  g.hip_range_median = Median(hrange);
  return g;
}

}  // namespace

std::optional<ReferenceAgreement> CompareWithReference(Segment s, const std::vector<OrientationPair>& pairs,
                                                       int64_t from_utime, int64_t to_utime, int64_t t0_utime) {
  std::vector<const OrientationPair*> in;
  for (const auto& p : pairs)
    if (p.utime >= from_utime && p.utime <= to_utime && IsFinite(p.ours) && IsFinite(p.ref)) in.push_back(&p);
  if (in.size() < 10) return std::nullopt;
  // C = the chordal mean of ours ref^-1 (signs aligned to the first).
  Quat sum{0, 0, 0, 0};
  const Quat first = Normalized(in[0]->ours * Conj(in[0]->ref));
  for (const auto* p : in) {
    Quat c = Normalized(p->ours * Conj(p->ref));
    if (Dot(c, first) < 0) c = -1.0 * c;
    sum = sum + c;
  }
  const Quat C = Normalized(sum);
  ReferenceAgreement a;
  a.segment = s;
  a.pairs = static_cast<int64_t>(in.size());
  double se = 0, si = 0, sh = 0;
  double st = 0, sth = 0, stt = 0, shh = 0;
  for (const auto* p : in) {
    const Quat d = Canonical(Normalized(p->ours * Conj(C * p->ref)));  // in our earth frame
    const double e = 2 * std::acos(std::min(1.0, d.w)) * kDeg;
    const double incl = 2 * std::acos(std::min(1.0, std::sqrt(d.w * d.w + d.z * d.z))) * kDeg;
    const double head = 2 * std::atan2(d.z, d.w) * kDeg;  // the twist about the vertical
    const double t = 1e-6 * static_cast<double>(p->utime - t0_utime);
    se += e * e, si += incl * incl, sh += head * head;
    a.max_deg = std::max(a.max_deg, e);
    st += t, sth += t * head, stt += t * t, shh += head;
    a.t_s.push_back(t);
    a.heading_diff_deg.push_back(head);
    a.inclination_diff_deg.push_back(incl);
  }
  const double n = static_cast<double>(in.size());
  a.rms_deg = std::sqrt(se / n);
  a.inclination_rms_deg = std::sqrt(si / n);
  a.heading_rms_deg = std::sqrt(sh / n);
  const double den = n * stt - st * st;
  a.heading_drift_deg_per_min = den > 0 ? 60 * (n * sth - st * shh) / den : 0;
  a.heading_spread_deg = Percentile(a.heading_diff_deg, 95) - Percentile(a.heading_diff_deg, 5);
  return a;
}

GaitReport EvaluateGait(const std::vector<interchange::PostureFrame>& frames, double from_s, double to_s,
                        const GaitOptions& o, int64_t t0_utime) {
  GaitReport r;
  if (frames.empty()) return r;
  const int64_t t0 = t0_utime ? t0_utime : frames.front().utime;
  std::vector<double> lh, rh;
  for (const auto& f : frames) {
    const double t = 1e-6 * static_cast<double>(f.utime - t0);
    if (t < from_s || (to_s >= 0 && t > to_s)) continue;
    bool tracked = false, settled = true;
    for (int s = 0; s < kNumSegments; ++s) {
      if (f.state[s] == 1) tracked = true;
      if (f.state[s] == 2 || f.state[s] == 3) settled = false;
    }
    if (!tracked || !settled) continue;
    if (r.t.empty()) r.t_from = t;
    r.t_to = t;
    r.t.push_back(t);
    for (int j = 0; j < body::kNumJoints; ++j) {
      const auto joint = static_cast<body::Joint>(j);
      r.angles[j].push_back(body::ComputeJointAngles(joint, f.q_WS[static_cast<int>(body::JointParent(joint))],
                                                       f.q_WS[static_cast<int>(body::JointChild(joint))]));
    }
  }
  r.frames = static_cast<int64_t>(r.t.size());
  if (r.t.empty()) return r;
  auto has = [&](Segment a, Segment b) {
    for (const auto& f : frames)
      if (f.state[static_cast<int>(a)] == 1 && f.state[static_cast<int>(b)] == 1) return true;
    return false;
  };
  using body::Joint;
  if (has(Segment::kLeftThigh, Segment::kLeftShank))
    r.left = Leg(r.t, r.angles[static_cast<int>(Joint::kLeftKnee)], r.angles[static_cast<int>(Joint::kLeftHip)], o);
  if (has(Segment::kRightThigh, Segment::kRightShank))
    r.right = Leg(r.t, r.angles[static_cast<int>(Joint::kRightKnee)], r.angles[static_cast<int>(Joint::kRightHip)], o);
  struct Peak {
    double t;
    int leg;
  };
  std::vector<Peak> all;
  for (double t : r.left.swing_peak_t) all.push_back({t, 0});
  for (double t : r.right.swing_peak_t) all.push_back({t, 1});
  std::sort(all.begin(), all.end(), [](const Peak& a, const Peak& b) { return a.t < b.t; });
  if (all.size() >= 2) {
    int alternating = 0;
    for (size_t i = 1; i < all.size(); ++i) alternating += all[i].leg != all[i - 1].leg;
    r.alternation = static_cast<double>(alternating) / static_cast<double>(all.size() - 1);
  }
  for (const auto& a : r.angles[static_cast<int>(Joint::kLeftHip)]) lh.push_back(a.flexion);
  for (const auto& a : r.angles[static_cast<int>(Joint::kRightHip)]) rh.push_back(a.flexion);
  r.hip_correlation = Correlation(lh, rh);
  auto rms = [&](Joint jt, bool abduction) {
    double sum = 0;
    for (const auto& a : r.angles[static_cast<int>(jt)]) sum += abduction ? a.abduction * a.abduction : a.rotation * a.rotation;
    return std::sqrt(sum / static_cast<double>(r.t.size()));
  };
  if (has(Segment::kLeftThigh, Segment::kLeftShank)) {
    r.hinge.left_abduction_rms = rms(Joint::kLeftKnee, true);
    r.hinge.left_rotation_rms = rms(Joint::kLeftKnee, false);
  }
  if (has(Segment::kRightThigh, Segment::kRightShank)) {
    r.hinge.right_abduction_rms = rms(Joint::kRightKnee, true);
    r.hinge.right_rotation_rms = rms(Joint::kRightKnee, false);
  }
  return r;
}

std::vector<interchange::PostureFrame> PoseFromReference(const FusedRecording& rec) {
  std::vector<interchange::PostureFrame> out;
  // Per segment: our sensor orientation and the reference, by sample time.
  std::array<std::map<int64_t, const OrientationPair*>, kNumSegments> by_t;
  bool any = false;
  for (int s = 0; s < kNumSegments; ++s)
    for (const auto& p : rec.pairs[s]) by_t[s][p.utime] = &p, any = true;
  if (!any) return out;
  std::array<std::optional<Quat>, kNumSegments> offset;  // q_ref(t_c)^-1 q_WS(t_c)
  bool started = false;
  for (const auto& f : rec.frames) {
    bool settled = true, tracked = false;
    for (int s = 0; s < kNumSegments; ++s) {
      if (f.state[s] == 1) tracked = true;
      if (f.state[s] == 2 || f.state[s] == 3) settled = false;
    }
    if (!settled || !tracked) continue;
    interchange::PostureFrame g = f;
    bool complete = true;
    for (int s = 0; s < kNumSegments && complete; ++s) {
      if (f.state[s] != 1 || by_t[s].empty()) continue;
      // The segment's newest sample at the posture: the last pair at or before the frame's time.
      auto it = by_t[s].upper_bound(f.utime);
      if (it == by_t[s].begin()) {
        complete = false;
        break;
      }
      --it;
      const OrientationPair& p = *it->second;
      if (!started) offset[s] = Conj(p.ref) * f.q_WS[s];
      if (!offset[s]) {
        complete = false;
        break;
      }
      g.q_WS[s] = Normalized(p.ref * *offset[s]);
    }
    if (!complete) continue;
    started = true;
    out.push_back(g);
  }
  return out;
}

}  // namespace mocap::ops
