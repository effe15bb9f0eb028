#include "mocap/fusion/posture_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <stdexcept>

#include "mocap/fusion/body_model.h"

namespace mocap::fusion {
namespace {

constexpr double kCm = 100.0;

void Indent(std::string* s, int d) { s->append(static_cast<size_t>(d), '\t'); }

std::string Fmt3(Vec3 v) {
  char b[96];
  std::snprintf(b, sizeof b, "%.4f %.4f %.4f", v.x, v.y, v.z);
  return b;
}

std::vector<Segment> Children(Segment p) {
  std::vector<Segment> c;
  for (int i = 0; i < kNumSegments; ++i) {
    const auto par = BodyModel::Parent(static_cast<Segment>(i));
    if (par && *par == p) c.push_back(static_cast<Segment>(i));
  }
  return c;
}

}  // namespace

Quat NedToBvh() {
  // x_bvh = -y_N (left), y_bvh = -z_N (up), z_bvh = x_N (forward = north).
  Mat3 M;
  M.m[0][0] = 0, M.m[0][1] = -1, M.m[0][2] = 0;
  M.m[1][0] = 0, M.m[1][1] = 0, M.m[1][2] = -1;
  M.m[2][0] = 1, M.m[2][1] = 0, M.m[2][2] = 0;
  return FromRotationMatrix(M);
}

std::string WriteBvh(const std::vector<PostureFrame>& frames, double frame_time) {
  if (frames.empty()) throw std::invalid_argument("WriteBvh: no postures");
  const PostureFrame& f0 = frames.front();
  const Quat m = NedToBvh();
  // Offsets from the first posture: the child's inboard end in the parent's frame.
  auto offset = [&](Segment s) -> Vec3 {
    const int i = static_cast<int>(s);
    const auto p = BodyModel::Parent(s);
    if (!p) return {0, 0, 0};
    const int pi = static_cast<int>(*p);
    return kCm * Rotate(m, RotateInverse(f0.q_WS[pi], f0.inboard[i] - f0.inboard[pi]));
  };
  auto end_site = [&](Segment s) {
    const int i = static_cast<int>(s);
    return kCm * Rotate(m, RotateInverse(f0.q_WS[i], f0.outboard[i] - f0.inboard[i]));
  };
  std::string h = "HIERARCHY\n";
  std::vector<Segment> order;  // channel order = depth-first
  std::function<void(Segment, int)> joint = [&](Segment s, int depth) {
    order.push_back(s);
    Indent(&h, depth);
    h += (depth == 0 ? "ROOT " : "JOINT ") + std::string(SegmentName(s)) + "\n";
    Indent(&h, depth);
    h += "{\n";
    Indent(&h, depth + 1);
    h += "OFFSET " + Fmt3(offset(s)) + "\n";
    Indent(&h, depth + 1);
    h += depth == 0 ? "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                    : "CHANNELS 3 Zrotation Yrotation Xrotation\n";
    const auto kids = Children(s);
    for (Segment c : kids) joint(c, depth + 1);
    Indent(&h, depth + 1);
    h += "End Site\n";
    Indent(&h, depth + 1);
    h += "{\n";
    Indent(&h, depth + 2);
    h += "OFFSET " + Fmt3(end_site(s)) + "\n";
    Indent(&h, depth + 1);
    h += "}\n";
    Indent(&h, depth);
    h += "}\n";
  };
  joint(Segment::kPelvis, 0);
  char buf[128];
  std::snprintf(buf, sizeof buf, "MOTION\nFrames: %zu\nFrame Time: %.7f\n", frames.size(), frame_time);
  h += buf;
  for (const PostureFrame& f : frames) {
    std::string line;
    for (Segment s : order) {
      const int i = static_cast<int>(s);
      const auto p = BodyModel::Parent(s);
      // Global rotation in the BVH frame, then local to the parent.
      const Quat g = m * f.q_WS[i] * Conj(m);
      const Quat local = p ? Conj(m * f.q_WS[static_cast<int>(*p)] * Conj(m)) * g : g;
      const EulerZYX e = ToEulerZYX(Normalized(local));
      if (!p) {
        const Vec3 pos = kCm * Rotate(m, f.inboard[i]);
        std::snprintf(buf, sizeof buf, "%.4f %.4f %.4f ", pos.x, pos.y, pos.z);
        line += buf;
      }
      std::snprintf(buf, sizeof buf, "%.5f %.5f %.5f ", e.yaw * 180 / M_PI, e.pitch * 180 / M_PI, e.roll * 180 / M_PI);
      line += buf;
    }
    line.back() = '\n';
    h += line;
  }
  return h;
}

double MedianFrameTime(const std::vector<PostureFrame>& frames) {
  std::vector<int64_t> dts;
  for (size_t i = 1; i < frames.size(); ++i) dts.push_back(frames[i].utime - frames[i - 1].utime);
  if (dts.empty()) return 0.01;
  std::nth_element(dts.begin(), dts.begin() + static_cast<long>(dts.size() / 2), dts.end());
  const int64_t m = dts[dts.size() / 2];
  return m > 0 ? 1e-6 * static_cast<double>(m) : 0.01;
}

std::string PostureCsvHeader() { return "utime,wearer,segment,state,qw,qx,qy,qz,in_x,in_y,in_z,out_x,out_y,out_z\n"; }

std::string PostureCsvRows(const std::string& wearer, const PostureFrame& f) {
  std::string out;
  char b[400];
  for (int i = 0; i < kNumSegments; ++i) {
    const Quat& q = f.q_WS[i];
    std::snprintf(b, sizeof b, "%lld,%s,%s,%d,%.9g,%.9g,%.9g,%.9g,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                  static_cast<long long>(f.utime), wearer.c_str(), std::string(SegmentName(static_cast<Segment>(i))).c_str(),
                  f.state[i], q.w, q.x, q.y, q.z, f.inboard[i].x, f.inboard[i].y, f.inboard[i].z, f.outboard[i].x,
                  f.outboard[i].y, f.outboard[i].z);
    out += b;
  }
  return out;
}

}  // namespace mocap::fusion
