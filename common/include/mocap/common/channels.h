#pragma once
// The LCM channel naming convention (lcmtypes/README.md). Pure string functions.
//
//   MOCAP/<wearer>/<segment>/MARG    marg_sample_t          calibrated samples
//   MOCAP/<wearer>/<segment>/RAW     marg_raw_sample_t      raw A/D samples
//   MOCAP/<wearer>/<segment>/HEALTH  sensor_health_t        sensor daemon health, 1 Hz
//   MOCAP/<wearer>/<segment>/ORIENT  segment_orientation_t  filter output per sensor
//   MOCAP/<wearer>/<segment>/REF     segment_orientation_t  the sensor's orientation by another system
//   MOCAP/<wearer>/POSTURE           body_posture_t         posture of the wearer
//   MOCAP/<wearer>/FIX               root_fix_t             position fixes of the wearer's antenna/tag
//   MOCAP/<wearer>/HEALTH            wearer_health_t        fusion's view of the wearer, 1 Hz
//   MOCAP/CMD, MOCAP/CMD_ACK         command_t, command_ack_t
//   MOCAP/NODE/<node>                node_status_t          process status, 1 Hz
//
// A wearer name is 1-32 characters of [A-Za-z0-9_-]; segment names are those of segments.h.
// An optional prefix (for example a test's own namespace "T123/") may stand before "MOCAP/".
#include <string>
#include <string_view>

#include "mocap/common/segments.h"

namespace mocap::channels {

bool IsValidWearerName(std::string_view wearer);

/// LCM's longest channel name (LCM_MAX_CHANNEL_NAME_LENGTH: lcm_publish refuses a longer one).
constexpr size_t kMaxLcmChannel = 63;
/// The one rule for a channel name that every mocap receiver, the recorder and the log reader
/// apply: 1..63 bytes of printable ASCII. A datagram or log event with another name is malformed.
bool IsValidLcmChannel(std::string_view channel);

std::string Marg(std::string_view wearer, Segment s, std::string_view prefix = "");
std::string Raw(std::string_view wearer, Segment s, std::string_view prefix = "");
std::string SensorHealth(std::string_view wearer, Segment s, std::string_view prefix = "");
std::string Orientation(std::string_view wearer, Segment s, std::string_view prefix = "");
/// MOCAP/<wearer>/<segment>/REF: a reference orientation of the segment's sensor from another
/// system (a device's own AHRS, an optical reference), segment_orientation_t.
std::string Reference(std::string_view wearer, Segment s, std::string_view prefix = "");
std::string Posture(std::string_view wearer, std::string_view prefix = "");
std::string Fix(std::string_view wearer, std::string_view prefix = "");
std::string WearerHealth(std::string_view wearer, std::string_view prefix = "");
std::string Command(std::string_view prefix = "");
std::string CommandAck(std::string_view prefix = "");
std::string NodeStatus(std::string_view node, std::string_view prefix = "");

/// Regex (LCM subscribe syntax, anchored by LCM) matching every MARG channel of one wearer, or of
/// all wearers when wearer is empty.
std::string MargRegex(std::string_view wearer = "", std::string_view prefix = "");
/// A literal text escaped for use inside an LCM subscription regex.
std::string EscapeForRegex(std::string_view text);
/// Regex matching the POSTURE channel of every wearer.
std::string PostureRegex(std::string_view prefix = "");

/// Parsed MOCAP/<wearer>/<segment>/<KIND> channel.
struct SegmentChannel {
  std::string wearer;
  Segment segment;
  std::string kind;  // "MARG", "RAW", "HEALTH", "ORIENT", "REF"
};
/// Parses a per-segment channel; false if it does not follow the convention.
bool ParseSegmentChannel(std::string_view channel, SegmentChannel* out, std::string_view prefix = "");

}  // namespace mocap::channels
