#include "mocap/common/channels.h"

namespace mocap::channels {
namespace {
std::string SegmentChannelName(std::string_view prefix, std::string_view wearer, Segment s,
                               std::string_view kind) {
  std::string c(prefix);
  c += "MOCAP/";
  c += wearer;
  c += '/';
  c += SegmentName(s);
  c += '/';
  c += kind;
  return c;
}
std::string WearerChannelName(std::string_view prefix, std::string_view wearer, std::string_view kind) {
  std::string c(prefix);
  c += "MOCAP/";
  c += wearer;
  c += '/';
  c += kind;
  return c;
}
std::string EscapeRegex(std::string_view s) {
  std::string out;
  for (char ch : s) {
    if (std::string_view(".^$|()[]{}*+?\\").find(ch) != std::string_view::npos) out += '\\';
    out += ch;
  }
  return out;
}
}  // namespace

bool IsValidWearerName(std::string_view w) {
  if (w.empty() || w.size() > 32) return false;
  for (char c : w) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

bool IsValidLcmChannel(std::string_view ch) {
  if (ch.empty() || ch.size() > kMaxLcmChannel) return false;
  for (char c : ch)
    if (c < 0x20 || c > 0x7e) return false;
  return true;
}

std::string Marg(std::string_view w, Segment s, std::string_view p) { return SegmentChannelName(p, w, s, "MARG"); }
std::string Raw(std::string_view w, Segment s, std::string_view p) { return SegmentChannelName(p, w, s, "RAW"); }
std::string SensorHealth(std::string_view w, Segment s, std::string_view p) {
  return SegmentChannelName(p, w, s, "HEALTH");
}
std::string Orientation(std::string_view w, Segment s, std::string_view p) {
  return SegmentChannelName(p, w, s, "ORIENT");
}
std::string Reference(std::string_view w, Segment s, std::string_view p) {
  return SegmentChannelName(p, w, s, "REF");
}
std::string Posture(std::string_view w, std::string_view p) { return WearerChannelName(p, w, "POSTURE"); }
std::string Fix(std::string_view w, std::string_view p) { return WearerChannelName(p, w, "FIX"); }
std::string WearerHealth(std::string_view w, std::string_view p) { return WearerChannelName(p, w, "HEALTH"); }
std::string Command(std::string_view p) { return std::string(p) + "MOCAP/CMD"; }
std::string CommandAck(std::string_view p) { return std::string(p) + "MOCAP/CMD_ACK"; }
std::string NodeStatus(std::string_view node, std::string_view p) {
  return std::string(p) + "MOCAP/NODE/" + std::string(node);
}

std::string MargRegex(std::string_view wearer, std::string_view p) {
  return EscapeRegex(p) + "MOCAP/" + (wearer.empty() ? std::string("[^/]+") : EscapeRegex(wearer)) +
         "/[a-z_]+/MARG";
}
std::string EscapeForRegex(std::string_view t) { return EscapeRegex(t); }

std::string PostureRegex(std::string_view p) { return EscapeRegex(p) + "MOCAP/[^/]+/POSTURE"; }

bool ParseSegmentChannel(std::string_view ch, SegmentChannel* out, std::string_view prefix) {
  if (ch.substr(0, prefix.size()) != prefix) return false;
  ch.remove_prefix(prefix.size());
  constexpr std::string_view kHead = "MOCAP/";
  if (ch.substr(0, kHead.size()) != kHead) return false;
  ch.remove_prefix(kHead.size());
  const size_t a = ch.find('/');
  if (a == std::string_view::npos) return false;
  const size_t b = ch.find('/', a + 1);
  if (b == std::string_view::npos) return false;
  const std::string_view wearer = ch.substr(0, a);
  const std::string_view seg = ch.substr(a + 1, b - a - 1);
  const std::string_view kind = ch.substr(b + 1);
  if (!IsValidWearerName(wearer)) return false;
  const auto s = SegmentFromName(seg);
  if (!s) return false;
  if (kind != "MARG" && kind != "RAW" && kind != "HEALTH" && kind != "ORIENT" && kind != "REF") return false;
  out->wearer = std::string(wearer);
  out->segment = *s;
  out->kind = std::string(kind);
  return true;
}

}  // namespace mocap::channels
