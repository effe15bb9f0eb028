#include "mocap/sensor/bvh.h"
#include "mocap/common/number.h"

#include <cmath>

#include <charconv>
#include <stdexcept>

namespace mocap::sensor {
namespace {

class Tokens {
 public:
  explicit Tokens(std::string_view t) : t_(t) {}
  bool Next(std::string_view* tok) {
    while (pos_ < t_.size() && std::isspace(static_cast<unsigned char>(t_[pos_]))) {
      if (t_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= t_.size()) return false;
    const size_t s = pos_;
    while (pos_ < t_.size() && !std::isspace(static_cast<unsigned char>(t_[pos_]))) ++pos_;
    *tok = t_.substr(s, pos_ - s);
    return true;
  }
  std::string_view Expect(const char* what) {
    std::string_view tok;
    if (!Next(&tok)) Fail(std::string("unexpected end of file, expected ") + what);
    return tok;
  }
  double Number() {
    const std::string_view tok = Expect("a number");
    double v = 0;
    if (!ParseNumber(tok, &v))
      Fail("'" + std::string(tok) + "' is not a finite number");
    return v;
  }
  [[noreturn]] void Fail(const std::string& msg) const {
    throw std::runtime_error("BVH line " + std::to_string(line_) + ": " + msg);
  }
  int line() const { return line_; }

 private:
  std::string_view t_;
  size_t pos_ = 0;
  int line_ = 1;
};

int ChannelCode(std::string_view c, const Tokens& tk) {
  if (c == "Xposition") return 0;
  if (c == "Yposition") return 1;
  if (c == "Zposition") return 2;
  if (c == "Xrotation") return 3;
  if (c == "Yrotation") return 4;
  if (c == "Zrotation") return 5;
  tk.Fail("unknown channel '" + std::string(c) + "'");
}

void ParseJoint(Tokens& tk, BvhClip& clip, int parent, std::string name, bool end_site) {
  BvhJoint j;
  j.name = std::move(name);
  j.parent = parent;
  j.end_site = end_site;
  if (tk.Expect("{") != "{") tk.Fail("expected '{'");
  const int self = static_cast<int>(clip.joints.size());
  clip.joints.push_back(j);
  while (true) {
    const std::string_view tok = tk.Expect("OFFSET, CHANNELS, JOINT, End or }");
    if (tok == "}") return;
    if (tok == "OFFSET") {
      Vec3 o;
      o.x = tk.Number();
      o.y = tk.Number();
      o.z = tk.Number();
      clip.joints[self].offset = o;
    } else if (tok == "CHANNELS") {
      const double c = tk.Number();
      if (!(c >= 0 && c <= 6) || c != std::floor(c)) tk.Fail("bad channel count");  // (2e127 was cast: fuzz_bvh)
      // Twice would index the frame past its end (fuzz_bvh: a heap overflow in ForwardKinematics).
      if (!clip.joints[self].channels.empty()) tk.Fail("CHANNELS given twice for one joint");
      const int n = static_cast<int>(c);
      clip.joints[self].first_channel = clip.num_channels;
      for (int i = 0; i < n; ++i) clip.joints[self].channels.push_back(ChannelCode(tk.Expect("channel"), tk));
      clip.num_channels += n;
    } else if (tok == "JOINT") {
      ParseJoint(tk, clip, self, std::string(tk.Expect("joint name")), false);
    } else if (tok == "End") {
      tk.Expect("Site");
      ParseJoint(tk, clip, self, clip.joints[self].name + "_end", true);
    } else {
      tk.Fail("unexpected '" + std::string(tok) + "'");
    }
  }
}

}  // namespace

int BvhClip::Find(std::string_view name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

BvhClip ParseBvh(std::string_view text) {
  Tokens tk(text);
  BvhClip clip;
  if (tk.Expect("HIERARCHY") != "HIERARCHY") tk.Fail("expected HIERARCHY");
  if (tk.Expect("ROOT") != "ROOT") tk.Fail("expected ROOT");
  ParseJoint(tk, clip, -1, std::string(tk.Expect("root name")), false);
  if (tk.Expect("MOTION") != "MOTION") tk.Fail("expected MOTION");
  if (tk.Expect("Frames:") != "Frames:") tk.Fail("expected 'Frames:'");
  const double nf = tk.Number();
  if (nf < 1 || nf > 1e7 || nf != std::floor(nf)) tk.Fail("bad frame count");
  if (tk.Expect("Frame") != "Frame" || tk.Expect("Time:") != "Time:") tk.Fail("expected 'Frame Time:'");
  clip.frame_time = tk.Number();
  if (!(clip.frame_time > 0)) tk.Fail("bad frame time");
  // Frame by frame as they come (a header that announces 10^7 frames costs nothing until they
  // are there): a short file ends with an error naming the line.
  const size_t frames = static_cast<size_t>(nf);
  for (size_t k = 0; k < frames; ++k) {
    std::vector<double> f(clip.num_channels);
    for (double& v : f) v = tk.Number();
    clip.frames.push_back(std::move(f));
  }
  return clip;
}

Quat ClipToNed() {
  // x_N = z_clip, y_N = -x_clip, z_N = -y_clip (a proper rotation).
  Mat3 M;
  M.m[0][0] = 0, M.m[0][1] = 0, M.m[0][2] = 1;
  M.m[1][0] = -1, M.m[1][1] = 0, M.m[1][2] = 0;
  M.m[2][0] = 0, M.m[2][1] = -1, M.m[2][2] = 0;
  return FromRotationMatrix(M);
}

std::vector<JointPose> ForwardKinematics(const BvhClip& clip, int frame, double unit_m) {
  const auto& f = clip.frames.at(static_cast<size_t>(frame));
  const Quat q_NC = ClipToNed();
  std::vector<JointPose> out(clip.joints.size());
  std::vector<Quat> q_clip(clip.joints.size());
  std::vector<Vec3> p_clip(clip.joints.size());
  for (size_t i = 0; i < clip.joints.size(); ++i) {
    const BvhJoint& j = clip.joints[i];
    Quat r = Quat::Identity();
    Vec3 pos = j.offset;
    for (size_t c = 0; c < j.channels.size(); ++c) {
      const double v = f[j.first_channel + c];
      const int code = j.channels[c];
      if (code < 3) {
        pos[code] = v;  // position channels replace the offset (the root)
      } else {
        const Vec3 axis = code == 3 ? Vec3{1, 0, 0} : code == 4 ? Vec3{0, 1, 0} : Vec3{0, 0, 1};
        r = r * FromAxisAngle(axis, v * M_PI / 180.0);
      }
    }
    if (j.parent < 0) {
      q_clip[i] = r;
      p_clip[i] = pos;
    } else {
      q_clip[i] = q_clip[j.parent] * r;
      p_clip[i] = p_clip[j.parent] + Rotate(q_clip[j.parent], pos);
    }
    // Joint frame mapped to NED: identity at the clip's rest axes.
    out[i].q_WJ = q_NC * q_clip[i] * Conj(q_NC);
    out[i].p_W = unit_m * Rotate(q_NC, p_clip[i]);
  }
  return out;
}

std::string CmuJointForSegment(Segment s) {
  switch (s) {
    case Segment::kPelvis: return "Hips";
    case Segment::kChest: return "Spine1";
    case Segment::kHead: return "Head";
    case Segment::kLeftUpperArm: return "LeftArm";
    case Segment::kLeftForearm: return "LeftForeArm";
    case Segment::kLeftHand: return "LeftHand";
    case Segment::kRightUpperArm: return "RightArm";
    case Segment::kRightForearm: return "RightForeArm";
    case Segment::kRightHand: return "RightHand";
    case Segment::kLeftThigh: return "LeftUpLeg";
    case Segment::kLeftShank: return "LeftLeg";
    case Segment::kLeftFoot: return "LeftFoot";
    case Segment::kRightThigh: return "RightUpLeg";
    case Segment::kRightShank: return "RightLeg";
    case Segment::kRightFoot: return "RightFoot";
  }
  return "Hips";
}

std::string CmuOutboardJoint(Segment s) {
  switch (s) {
    case Segment::kPelvis: return "Spine";
    case Segment::kChest: return "Neck1";
    case Segment::kHead: return "Head_end";
    case Segment::kLeftUpperArm: return "LeftForeArm";
    case Segment::kLeftForearm: return "LeftHand";
    case Segment::kLeftHand: return "LeftHandIndex1";
    case Segment::kRightUpperArm: return "RightForeArm";
    case Segment::kRightForearm: return "RightHand";
    case Segment::kRightHand: return "RightHandIndex1";
    case Segment::kLeftThigh: return "LeftLeg";
    case Segment::kLeftShank: return "LeftFoot";
    case Segment::kLeftFoot: return "LeftToeBase";
    case Segment::kRightThigh: return "RightLeg";
    case Segment::kRightShank: return "RightFoot";
    case Segment::kRightFoot: return "RightToeBase";
  }
  return "Spine";
}

}  // namespace mocap::sensor
