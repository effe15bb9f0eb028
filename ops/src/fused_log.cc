// Reading a fused recording's log for the evaluation (I/O; the scoring itself is gait_eval.cc).
#include <map>

#include "lcm_conversions.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/io/lcm_log.h"
#include "mocap/ops/gait_eval.h"
#include "mocap/segment_orientation_t.hpp"

namespace mocap::ops {

FusedRecording LoadFusedRecording(const std::string& path, const std::string& wearer, const std::string& prefix) {
  FusedRecording r;
  r.wearer = wearer;
  using PerSegment = std::array<std::map<int64_t, Quat>, kNumSegments>;
  std::map<std::string, PerSegment> ours, ref;  // by wearer
  io::LcmLogReader log(path);
  io::LogEvent ev;
  auto q4 = [](const double* q) { return Normalized(Quat{q[0], q[1], q[2], q[3]}); };
  while (log.Next(&ev)) {
    const bool posture = ev.channel.size() > 8 && ev.channel.compare(ev.channel.size() - 8, 8, "/POSTURE") == 0;
    channels::SegmentChannel sc;
    const bool seg = !posture && channels::ParseSegmentChannel(ev.channel, &sc, prefix);
    if (posture) {
      body_posture_t p;
      if (!DecodeLcm(&p, ev.data.data(), ev.data.size())) {
        ++r.undecodable;
        continue;
      }
      if (r.wearer.empty()) r.wearer = p.wearer;
      if (p.wearer != r.wearer || ev.channel != channels::Posture(r.wearer, prefix)) continue;
      r.frames.push_back(fusion::ToPostureFrame(p));
    } else if (seg && (sc.kind == "ORIENT" || sc.kind == "REF")) {
      segment_orientation_t o;
      if (!DecodeLcm(&o, ev.data.data(), ev.data.size()) || o.segment != static_cast<int8_t>(sc.segment)) {
        ++r.undecodable;
        continue;
      }
      if (o.wearer != sc.wearer || (!wearer.empty() && o.wearer != wearer)) continue;
      auto& m = sc.kind == "ORIENT" ? ours[o.wearer] : ref[o.wearer];
      m[static_cast<int>(sc.segment)][o.utime] = q4(o.q_wsensor);
      ++(sc.kind == "ORIENT" ? r.orient : r.ref);
    }
  }
  r.damage = log.damage();
  PerSegment& mine = ours[r.wearer];
  PerSegment& theirs = ref[r.wearer];
  for (int s = 0; s < kNumSegments; ++s)
    for (const auto& [t, q] : mine[s]) {
      auto it = theirs[s].find(t);
      if (it != theirs[s].end()) r.pairs[s].push_back({t, q, it->second});
    }
  return r;
}

}  // namespace mocap::ops
