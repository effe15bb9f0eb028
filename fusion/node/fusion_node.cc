#include "fusion_node.h"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "mocap/common/lcm_decode.h"
#include "mocap/common/number.h"
#include "mocap/io/line_reader.h"
#include "mocap/io/udpm_receiver.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/segment_orientation_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/key_value.h"
#include "mocap/fusion/attitude_params_table.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/node_status_t.hpp"
#include "mocap/sensor_health_t.hpp"
#include "mocap/root_fix_t.hpp"
#include "mocap/wearer_health_t.hpp"

namespace mocap::fusion {


// ---------------------------------------------------------------------------------------------
// Configuration

std::string FusionConfig::KeysHelp() {
  return "  lcm_url               LCM URL (default $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)\n"
         "  channel_prefix        text before MOCAP/ in every channel (default none)\n"
         "  auth_key_file         the site key ([siphash|blake2b] 64 hex digits, a file only its owner may read: mode 0600): every\n"
         "                        message published carries a MAC (link/auth.h), every message received must carry\n"
         "                        a valid one from a sender not replaying, else it is dropped and counted\n"
         "                        (node status auth_*); commands without one are refused. Empty = off (default)\n"
         "  node_name             this process's name in its node status (MOCAP/NODE/<name>) and command answers,\n"
         "                        [A-Za-z0-9_-]{1,32}; a body computer's is fusiond-<wearer>, so that the base's\n"
         "                        group can tell them apart (default fusiond)\n"
         "  wearers               space-separated wearer names to serve; empty = every wearer seen (default)\n"
         "  rate_hz               posture rate, Hz, 1..1000 (default 100)\n"
         "  height                default standing height of a wearer, m (default 1.75)\n"
         "  wearer.<name>.height  standing height of one wearer, m (segment lengths from standard ratios)\n"
         "  wearer.<name>.sex     female | male | unspecified: the segment lengths (and masses) from de Leva's\n"
         "                        sex-specific table (1996) instead of Winter's unisex one (default unspecified)\n"
         "  wearer.<name>.mass    body mass, kg, for the segment masses (0 = unknown, default)\n"
         "  wearer.<name>.length.<segment>, .hip_half_width, .shoulder_half_width, .foot_drop, .hip_drop\n"
         "                        measured dimensions of one wearer, m (override the ratios)\n"
         "  wearer.<name>.mount.<segment>  w x y z: a known sensor mounting, the sensor's orientation in the\n"
         "                        segment's frame (x forward, y right, z down in the reference pose); that\n"
         "                        segment is posed from the first sample, and a capture leaves it alone\n"
         "  wearer.<name>.segments  the segments the wearer wears sensors on (space-separated names, or all):\n"
         "                        a reference-pose capture is refused, naming them, while any has no live\n"
         "                        sensor (mocap-launch sets it from the site; default: whatever is live)\n"
         "  publish_on_arrival    publish a wearer's posture as soon as every live segment has a new sample (at\n"
         "                        most one per 0.8 posture period of sample time); when no complete set has\n"
         "                        come for 1.5 periods (a stalled sensor) the rate_hz tick publishes. Either way a\n"
         "                        posture is of one instant: every segment interpolated to it, a late one held\n"
         "                        and marked by segment_age_us (default true)\n"
         "  posture_instant       the instant a posture is of: complete = the newest every live segment has\n"
         "                        reached, each segment interpolated (slerp) to it: exact, and it waits for the\n"
         "                        last sensor (up to one sample period when the sensors are not synchronised);\n"
         "                        newest = the newest sample's instant, every other segment carried forward to\n"
         "                        it with its own gyro (at most predict_max; body_posture_t.FLAG_PREDICTED):\n"
         "                        the lowest latency (default complete)\n"
         "  predict_max           s; posture_instant = newest carries a segment forward at most this far, an\n"
         "                        older one is held (late: segment_age_us) (default 0.05)\n"
         "  publish_orientations  with each posture, every live segment's filter output on\n"
         "                        MOCAP/<wearer>/<segment>/ORIENT (segment_orientation_t: segment and sensor\n"
         "                        orientation, gyro bias, filter flags) (default false)\n"
         "  capture_after         s after a wearer's first sample: capture the reference pose (-1 = on command\n"
         "                        only: CMD_CAPTURE_REFERENCE_POSE) (default -1)\n"
         "  capture_max_rate      a reference pose is captured only while every segment turns slower than this,\n"
         "                        deg/s; a command is refused and says which segment moves, capture_after waits\n"
         "                        for stillness (default 20)\n"
         "  state_file            where the node keeps what a restart must not lose: each wearer's captured\n"
         "                        alignment, its sensors' gyro biases and its counters; restored at start for\n"
         "                        every wearer saved (capture_after does not capture them again); written every\n"
         "                        state_period s, after every capture or alignment and at the stop ('' = none)\n"
         "                        (default '')\n"
         "  state_period          s between saves of state_file (default 5)\n"
         "  state_max_age         s; a state file older than this is not restored (default 600)\n"
         "  capture_heading       the wearer's facing direction for that capture, deg from north (default 0)\n"
         "  capture_posture       the posture the wearer stands in for a capture: neutral = how people stand\n"
         "                        (hips 3 and knees 5 deg flexed, feet flat: ankles 2 deg, elbows 10 deg) | zero =\n"
         "                        the paper's reference pose (straight limbs) | 'hip knee ankle elbow' flexion, deg\n"
         "                        (default neutral)\n"
         "  declination           the site's magnetic declination, deg east of true north (default 0)\n"
         "  stale_timeout         s without a sample before a segment is held and flagged stale (default 0.25)\n"
         "  health_period         s between wearer_health_t messages (default 1)\n"
         "  duration              stop after this many seconds, 0 = until SIGINT/SIGTERM (default 0)\n"
         "  velocity_aiding       the wearer's acceleration from its fixes' velocity (a GNSS receiver's Doppler\n"
         "                        velocity, else the root filter's) is subtracted from every sensor's specific\n"
         "                        force, so speeding up or running a curve does not tilt the filters (default true)\n"
         "  fast_receive          udpm:// URLs: receive LCM's multicast protocol with recvmmsg, many\n"
         "                        datagrams per system call, instead of LCM's receive thread (default true)\n"
         "  max_wearers           wearers tracked at once; a new wearer name beyond it is counted (wearers_refused)\n"
         "                        and ignored (default 256)\n"
         "  wearer_timeout        s without an accepted sample before a wearer not listed in `wearers` is forgotten\n"
         "                        (counted: wearers_expired); 0 = never (default 30)\n"
         "  max_commands_per_s    commands carried out per second, bursts of 2 s worth; more are counted\n"
         "                        (commands_rate_limited) and ignored (default 20)\n"
         "  receive.max_message_bytes  largest fragmented LCM message reassembled (default 4194304)\n"
         "  receive.max_partial_bytes  bytes held for all incomplete fragmented messages (default 16777216)\n"
         "  receive.max_partials       incomplete fragmented messages held at once, one per sender (default 64)\n"
         "  receive.partial_timeout    s before an incomplete fragmented message is dropped (default 1)\n"
         "  root_source           body = the root from the legs: foot contact (heel and toe of each foot), a stance\n"
         "                        foot stands still on the ground, the pelvis height follows from the legs, the\n"
         "                        root moves stance to stance between fixes and the fixes pull its drift out\n"
         "                        slowly (root.fix_time_constant); needs both thighs, shanks and feet tracked,\n"
         "                        else (and with root_source = fixes) the root is the smoothed fixes alone.\n"
         "                        Before the first fix the body root stands over the site origin, ROOT_NONE\n"
         "                        (default body)\n"
         "  functional_calibration  after a capture, refine the segment frames from movement: knees, elbows or\n"
         "                        'knees elbows': each hinge's axis identified from its two sensors' rates\n"
         "                        (Seel et al. 2014) becomes both segments' lateral axis, correcting a standing\n"
         "                        posture that was not the assumed one (default none)\n"
         "  functional_calibration_seconds  s of movement (walking, a few flexions) it uses, 2..30, sampled at\n"
         "                        50 Hz (default 8)\n"
         "  root.ground           the ground's height above the site origin, m, or 'fixes' (their vertical\n"
         "                        averaged over root.ground_fix_time_constant) (default 0)\n"
         "  root.fix_time_constant  s; the drift towards the fixes is pulled out at error / this, faster for an\n"
         "                        error beyond 2 sigma of the smoothed fixes (default 8)\n"
         "  root.contact_speed, root.release_speed, root.still_speed  m/s: a heel or toe slower than\n"
         "                        contact_speed over the ground begins a contact, faster than release_speed\n"
         "                        ends it, and counts fully in the root below still_speed (default 0.5, 0.8, 0.2)\n"
         "  root.rise_speed       m/s: a point in contact rising faster than this has no weight in the root\n"
         "                        (full below half of it; 0 = off) (default 0.2)\n"
         "  root.contact_height   m: a contact begins below this height above the ground (default 0.05)\n"
         "  root.ramp_time        s: a contact's weight rises or falls over this (default 0.03)\n"
         "  root.flight_force, root.landing_force  x g: the pelvis sensor's specific force below flight_force\n"
         "                        is a flight (no contact) until above landing_force (default 0.35, 0.6)\n"
         "  root.ground_time_constant  s: a stance point settles onto the ground (default 0.04)\n"
         "  root.ground_fix_time_constant  s: the ground from the fixes averages over this (default 60)\n"
         "  root.velocity_window  s: a point's motion is differenced over this (default 0.01)\n"
         "  attitude.<param>      any attitude filter parameter (see mocap-filter --help)\n";
}

void FusionConfig::Set(const std::string& key, const std::string& v, const std::string& where) {
  const std::string w = where.empty() ? key : where + ": " + key;
  if (key == "lcm_url") lcm_url = v;
  else if (key == "channel_prefix") channel_prefix = v;
  else if (key == "auth_key_file") auth_key_file = v;
  else if (key == "node_name") node_name = v;
  else if (key == "wearers") {
    wearers.clear();
    std::istringstream in(v);
    for (std::string n; in >> n;) wearers.push_back(n);
  } else if (key == "rate_hz") rate_hz = ParseDouble(v, w);
  else if (key == "height") height = ParseDouble(v, w);
  else if (key == "capture_after") capture_after = ParseDouble(v, w);
  else if (key == "capture_max_rate") capture_max_rate_deg = ParseDouble(v, w);
  else if (key == "state_file") state_file = v;
  else if (key == "state_period") state_period = ParseDouble(v, w);
  else if (key == "state_max_age") state_max_age = ParseDouble(v, w);
  else if (key == "publish_on_arrival") publish_on_arrival = ParseBool(v, w);
  else if (key == "posture_instant") posture_instant = v;
  else if (key == "predict_max") predict_max = ParseDouble(v, w);
  else if (key == "publish_orientations") publish_orientations = ParseBool(v, w);
  else if (key == "capture_heading") capture_heading_deg = ParseDouble(v, w);
  else if (key == "capture_posture") {
    try {
      capture_posture = body::StandingPosture::Parse(v);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(w + ": " + e.what());
    }
  }
  else if (key == "stale_timeout") stale_timeout = ParseDouble(v, w);
  else if (key == "declination") declination_deg = ParseDouble(v, w);
  else if (key == "health_period") health_period = ParseDouble(v, w);
  else if (key == "duration") duration = ParseDouble(v, w);
  else if (key == "fast_receive") fast_receive = ParseBool(v, w);
  else if (key == "velocity_aiding") velocity_aiding = ParseBool(v, w);
  else if (key == "max_wearers") max_wearers = static_cast<int>(ParseDouble(v, w));
  else if (key == "wearer_timeout") wearer_timeout = ParseDouble(v, w);
  else if (key == "max_commands_per_s") max_commands_per_s = ParseDouble(v, w);
  else if (key == "root_source") root_source = v;
  else if (key == "functional_calibration") {
    functional_calibration.clear();
    std::istringstream in(v);
    for (std::string n; in >> n;) functional_calibration.push_back(n);
  } else if (key == "functional_calibration_seconds") functional_calibration_seconds = ParseDouble(v, w);
  else if (key == "root.ground") {
    body_root.ground_from_fixes = v == "fixes";
    if (!body_root.ground_from_fixes) body_root.ground_z = -ParseDouble(v, w);  // a height; W is NED
  } else if (key == "root.fix_time_constant") body_root.fix_time_constant = ParseDouble(v, w);
  else if (key == "root.contact_speed") body_root.contact_speed = ParseDouble(v, w);
  else if (key == "root.release_speed") body_root.release_speed = ParseDouble(v, w);
  else if (key == "root.still_speed") body_root.still_speed = ParseDouble(v, w);
  else if (key == "root.rise_speed") body_root.rise_speed = ParseDouble(v, w);
  else if (key == "root.contact_height") body_root.contact_height = ParseDouble(v, w);
  else if (key == "root.ramp_time") body_root.ramp_time = ParseDouble(v, w);
  else if (key == "root.flight_force") body_root.flight_force = ParseDouble(v, w);
  else if (key == "root.landing_force") body_root.landing_force = ParseDouble(v, w);
  else if (key == "root.ground_time_constant") body_root.ground_time_constant = ParseDouble(v, w);
  else if (key == "root.ground_fix_time_constant") body_root.ground_fix_time_constant = ParseDouble(v, w);
  else if (key == "root.velocity_window") body_root.velocity_window = ParseDouble(v, w);
  else if (key == "receive.max_message_bytes") receive.max_message_bytes = static_cast<size_t>(ParseDouble(v, w));
  else if (key == "receive.max_partial_bytes") receive.max_partial_bytes = static_cast<size_t>(ParseDouble(v, w));
  else if (key == "receive.max_partials") receive.max_partials = static_cast<int>(ParseDouble(v, w));
  else if (key == "receive.partial_timeout")
    receive.partial_timeout_us = static_cast<int64_t>(ParseDouble(v, w) * 1e6);
  else if (key.rfind("attitude.", 0) == 0) {
    try {
      SetAttitudeParam(&attitude, key.substr(9), v);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(w + ": " + e.what());
    }
  } else if (key.rfind("wearer.", 0) == 0 && key.find('.', 7) != std::string::npos) {
    const size_t dot = key.find('.', 7);
    const std::string name = key.substr(7, dot - 7), what = key.substr(dot + 1);
    if (what == "height") {
      wearer_height[name] = ParseDouble(v, w);
    } else if (what == "sex") {
      const auto sx = body::SexFromName(v);
      if (!sx) throw std::invalid_argument(w + ": '" + v + "' is not female, male or unspecified");
      wearer_sex[name] = *sx;
    } else if (what == "mass") {
      wearer_dims[name]["mass"] = ParseDouble(v, w);
    } else if (what.rfind("mount.", 0) == 0 && SegmentFromName(what.substr(6))) {
      std::istringstream in(v);
      std::string a[4], extra;
      for (auto& x : a) in >> x;
      if (in >> extra || a[3].empty()) throw std::invalid_argument(w + ": want 'w x y z' (a quaternion)");
      double q[4];
      for (int k = 0; k < 4; ++k) q[k] = ParseDouble(a[k], w);
      const Quat m{q[0], q[1], q[2], q[3]};
      if (!IsFinite(m) || !(Norm(m) > 0.5 && Norm(m) < 2)) throw std::invalid_argument(w + ": not a rotation (|q| far from 1)");
      wearer_mounts[name][*SegmentFromName(what.substr(6))] = Normalized(m);
    } else if (what == "segments") {
      std::istringstream in(v);
      std::vector<Segment> segs;
      for (std::string x; in >> x;) {
        if (x == "all") {
          for (int i = 0; i < body::kSegments; ++i) segs.push_back(static_cast<Segment>(i));
        } else if (const auto seg = SegmentFromName(x)) {
          segs.push_back(*seg);
        } else {
          throw std::invalid_argument(w + ": '" + x + "' is not a segment (pelvis, chest, head, l_upper_arm, ..., r_foot, or all)");
        }
      }
      if (segs.empty()) throw std::invalid_argument(w + ": no segment named");
      std::sort(segs.begin(), segs.end());
      segs.erase(std::unique(segs.begin(), segs.end()), segs.end());
      wearer_segments[name] = segs;
    } else if ((what.rfind("length.", 0) == 0 && SegmentFromName(what.substr(7))) || what == "hip_half_width" ||
               what == "shoulder_half_width" || what == "foot_drop" || what == "hip_drop") {
      wearer_dims[name][what] = ParseDouble(v, w);
    } else {
      throw std::invalid_argument(w + ": unknown key (wearer.<name>.height, .sex, .mass, .length.<segment>, .hip_half_width, "
                                      ".shoulder_half_width, .foot_drop, .hip_drop, .mount.<segment>, .segments)");
    }
  } else {
    throw std::invalid_argument(w + ": unknown key (see --help)");
  }
}

void FusionConfig::Validate() const {
  auto bad = [](const std::string& k, const std::string& why) { throw std::invalid_argument(k + ": " + why); };
  for (const auto& n : wearers)
    if (!channels::IsValidWearerName(n)) bad("wearers", "'" + n + "' is not [A-Za-z0-9_-]{1,32}");
  if (!channels::IsValidWearerName(node_name)) bad("node_name", "'" + node_name + "' is not [A-Za-z0-9_-]{1,32}");
  if (!(rate_hz >= 1 && rate_hz <= 1000)) bad("rate_hz", "must be in 1..1000");
  if (posture_instant != "complete" && posture_instant != "newest")
    bad("posture_instant", "'" + posture_instant + "' is not complete or newest");
  if (!(predict_max >= 0 && predict_max <= 0.5)) bad("predict_max", "must be in [0, 0.5] s");
  if (root_source != "body" && root_source != "fixes") bad("root_source", "'" + root_source + "' is not body or fixes");
  for (const auto& h : functional_calibration)
    if (h != "knees" && h != "elbows") bad("functional_calibration", "'" + h + "' is not knees or elbows");
  if (!(functional_calibration_seconds >= 2 && functional_calibration_seconds <= 30))
    bad("functional_calibration_seconds", "must be in 2..30 s");
  body_root.Validate();  // names its root.* key
  if (!lcm_url.empty()) io::ValidateLcmUrl(lcm_url);
  if (!(height >= 0.5 && height <= 2.5)) bad("height", "must be in [0.5, 2.5] m");
  for (const auto& [n, h] : wearer_height)
    if (!(h >= 0.5 && h <= 2.5)) bad("wearer." + n + ".height", "must be in [0.5, 2.5] m");
  for (const auto& [n, d] : wearer_dims) {
    try {
      DimensionsOf(n).Validate();
    } catch (const std::invalid_argument& e) {
      bad("wearer." + n, e.what());
    }
  }
  if (!(stale_timeout > 0)) bad("stale_timeout", "must be > 0");
  if (!(capture_max_rate_deg > 0 && capture_max_rate_deg <= 1000)) bad("capture_max_rate", "must be in (0, 1000] deg/s");
  if (!(state_period >= 0.1 && state_period <= 3600)) bad("state_period", "must be in 0.1..3600 s");
  if (!(state_max_age > 0)) bad("state_max_age", "must be > 0 s");
  if (!(health_period > 0)) bad("health_period", "must be > 0");
  if (!(duration >= 0)) bad("duration", "must be >= 0");
  if (!(max_wearers >= 1 && max_wearers <= 100000)) bad("max_wearers", "must be in 1..100000");
  if (static_cast<int>(wearers.size()) > max_wearers) bad("max_wearers", "is smaller than the wearers listed");
  if (!(wearer_timeout >= 0)) bad("wearer_timeout", "must be >= 0");
  if (!(max_commands_per_s > 0)) bad("max_commands_per_s", "must be > 0");
  if (!(receive.max_message_bytes >= 1024 && receive.max_message_bytes <= (1u << 30)))
    bad("receive.max_message_bytes", "must be in 1024..1073741824");
  if (!(receive.max_partial_bytes >= receive.max_message_bytes))
    bad("receive.max_partial_bytes", "must be >= receive.max_message_bytes");
  if (!(receive.max_partials >= 1 && receive.max_partials <= 100000)) bad("receive.max_partials", "must be in 1..100000");
  if (!(receive.partial_timeout_us > 0)) bad("receive.partial_timeout", "must be > 0");
  try {
    attitude.Validate();
  } catch (const std::invalid_argument& e) {
    bad("attitude", e.what());
  }
}

body::BodyDimensions FusionConfig::DimensionsOf(const std::string& name) const {
  const auto h = wearer_height.find(name);
  const auto sx = wearer_sex.find(name);
  body::BodyDimensions d = body::BodyDimensions::FromStature(h != wearer_height.end() ? h->second : height,
                                                             sx != wearer_sex.end() ? sx->second : body::Sex::kUnspecified);
  const auto it = wearer_dims.find(name);
  if (it == wearer_dims.end()) return d;
  for (const auto& [what, v] : it->second) {
    if (what == "hip_half_width") d.hip_half_width = v;
    else if (what == "shoulder_half_width") d.shoulder_half_width = v;
    else if (what == "foot_drop") d.foot_drop = v;
    else if (what == "hip_drop") d.hip_drop = v;
    else if (what == "mass") d.mass_kg = v;
    else d.length[static_cast<int>(*SegmentFromName(what.substr(7)))] = v;
  }
  return d;
}

std::string FusionConfig::Dump() const {
  std::ostringstream o;
  o << "# mocap-fusiond effective configuration\nlcm_url = " << lcm_url << "\nchannel_prefix = " << channel_prefix << "\nauth_key_file = " << auth_key_file
    << "\nnode_name = " << node_name << "\nwearers =";
  for (const auto& w : wearers) o << " " << w;
  o << "\nrate_hz = " << rate_hz << "\nheight = " << height;
  for (const auto& [n, h] : wearer_height) o << "\nwearer." << n << ".height = " << h;
  for (const auto& [n, sx] : wearer_sex) o << "\nwearer." << n << ".sex = " << body::SexName(sx);
  for (const auto& [n, d] : wearer_dims)
    for (const auto& [what, v] : d) o << "\nwearer." << n << "." << what << " = " << v;
  for (const auto& [n, m] : wearer_mounts)
    for (const auto& [seg, q] : m)
      o << "\nwearer." << n << ".mount." << SegmentName(seg) << " = " << std::setprecision(17) << q.w << " " << q.x << " "
        << q.y << " " << q.z << std::setprecision(6);
  for (const auto& [n, segs] : wearer_segments) {
    o << "\nwearer." << n << ".segments =";
    for (const Segment seg : segs) o << " " << SegmentName(seg);
  }
  o << "\npublish_on_arrival = " << (publish_on_arrival ? "true" : "false")
    << "\npublish_orientations = " << (publish_orientations ? "true" : "false") << "\nposture_instant = " << posture_instant
    << "\npredict_max = " << predict_max << "\nroot_source = " << root_source << "\nfunctional_calibration =";
  for (const auto& h : functional_calibration) o << " " << h;
  o << "\nfunctional_calibration_seconds = " << functional_calibration_seconds << "\nroot.ground = ";
  if (body_root.ground_from_fixes) o << "fixes";
  else o << -body_root.ground_z;
  o << "\nroot.fix_time_constant = " << body_root.fix_time_constant << "\nroot.contact_speed = " << body_root.contact_speed
    << "\nroot.release_speed = " << body_root.release_speed << "\nroot.still_speed = " << body_root.still_speed << "\nroot.rise_speed = " << body_root.rise_speed
    << "\nroot.contact_height = " << body_root.contact_height << "\nroot.ramp_time = " << body_root.ramp_time
    << "\nroot.flight_force = " << body_root.flight_force << "\nroot.landing_force = " << body_root.landing_force
    << "\nroot.ground_time_constant = " << body_root.ground_time_constant
    << "\nroot.ground_fix_time_constant = " << body_root.ground_fix_time_constant
    << "\nroot.velocity_window = " << body_root.velocity_window;
  o << "\ncapture_max_rate = " << capture_max_rate_deg << "\nstate_file = " << state_file
    << "\nstate_period = " << state_period << "\nstate_max_age = " << state_max_age;
  o << "\ncapture_after = " << capture_after << "\ncapture_heading = " << capture_heading_deg << "\ncapture_posture = "
    << capture_posture.ToString()
    << "\ndeclination = " << declination_deg << "\nstale_timeout = " << stale_timeout
    << "\nhealth_period = " << health_period << "\nduration = " << duration
    << "\nfast_receive = " << (fast_receive ? "true" : "false")
    << "\nvelocity_aiding = " << (velocity_aiding ? "true" : "false") << "\nmax_wearers = " << max_wearers
    << "\nwearer_timeout = " << wearer_timeout << "\nmax_commands_per_s = " << max_commands_per_s
    << "\nreceive.max_message_bytes = " << receive.max_message_bytes
    << "\nreceive.max_partial_bytes = " << receive.max_partial_bytes
    << "\nreceive.max_partials = " << receive.max_partials
    << "\nreceive.partial_timeout = " << 1e-6 * static_cast<double>(receive.partial_timeout_us) << "\n";
  std::istringstream params(DescribeAttitudeParams(attitude));
  for (std::string line; std::getline(params, line);) o << "attitude." << line.substr(0, line.find('#')) << "\n";
  return o.str();
}

// ---------------------------------------------------------------------------------------------
// Node

FusionNode::FusionNode(const FusionConfig& cfg, lcm::LCM* external, const NodeClock* clock)
    : cfg_(cfg), own_lcm_(external ? nullptr : new lcm::LCM(cfg.lcm_url)), lcm_(external ? *external : *own_lcm_),
      clock_(clock ? clock : &real_clock_),
      mocap_prefix_(cfg.channel_prefix + "MOCAP/"),
      command_channel_(channels::Command(cfg.channel_prefix)) {
  if (!lcm_.good()) throw std::runtime_error("cannot open LCM " + cfg.lcm_url);
  if (!cfg_.auth_key_file.empty()) {
    // The counter starts at the wall clock in us: a restart of this role goes on above it.
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    std::string role = std::string("fusiond/") + host;
    for (const auto& w : cfg_.wearers) role += "/" + w;
    try {
      auth_ = link::MessageAuth(link::ParseSiteKey(io::ReadSecretFile(cfg_.auth_key_file)), role,
                                static_cast<uint64_t>(WallUtime()));
    } catch (const std::exception& e) {
      throw std::invalid_argument(std::string("auth_key_file: ") + e.what());
    }
  }
  for (const auto& h : cfg_.functional_calibration) {
    if (h == "knees") hinges_.insert(hinges_.end(), {{Segment::kLeftThigh, Segment::kLeftShank}, {Segment::kRightThigh, Segment::kRightShank}});
    if (h == "elbows")
      hinges_.insert(hinges_.end(), {{Segment::kLeftUpperArm, Segment::kLeftForearm}, {Segment::kRightUpperArm, Segment::kRightForearm}});
  }
  LoadState();
  for (const auto& w : cfg_.wearers) Find(w, true)->configured = true;
  io::UdpmAddress addr;
  if (!external && cfg_.fast_receive && io::ParseUdpmUrl(cfg_.lcm_url, &addr)) {
    // LCM opens its receive socket on the first subscription only: with none, lcm_ only publishes.
    receiver_ = std::make_unique<io::UdpmReceiver>(addr, cfg_.receive);
    return;
  }
  const std::string regex = cfg_.wearers.size() == 1 ? channels::MargRegex(cfg_.wearers[0], cfg_.channel_prefix)
                                                     : channels::MargRegex("", cfg_.channel_prefix);
  auto* s = lcm_.subscribe(regex, &FusionNode::OnLcm, this);
  s->setQueueCapacity(10000);
  lcm_.subscribe(channels::Command(cfg_.channel_prefix), &FusionNode::OnLcm, this);
  lcm_.subscribe(channels::EscapeForRegex(cfg_.channel_prefix) + "MOCAP/[^/]+/FIX", &FusionNode::OnLcm, this);
}

template <typename Msg>
void FusionNode::Publish(const std::string& channel, const Msg& m) {
  if (!sink_ && !auth_.enabled()) {
    lcm_.publish(channel, &m);
    return;
  }
  const int n = m.getEncodedSize();
  if (encode_buf_.size() < static_cast<size_t>(n)) encode_buf_.resize(static_cast<size_t>(n));
  m.encode(encode_buf_.data(), 0, n);
  const void* data = encode_buf_.data();
  int size = n;
  if (auth_.enabled()) {
    sign_buf_ = auth_.Wrap(channel, std::string_view(reinterpret_cast<const char*>(encode_buf_.data()), static_cast<size_t>(n)));
    data = sign_buf_.data();
    size = static_cast<int>(sign_buf_.size());
  }
  if (sink_) sink_(channel, data, size);
  else lcm_.publish(channel, data, static_cast<unsigned>(size));
}

void FusionNode::OnLcm(const lcm::ReceiveBuffer* rb, const std::string& channel) {
  Deliver(channel, rb->data, static_cast<int>(rb->data_size));
}

void FusionNode::Deliver(const std::string& channel, const void* data, int size) {
  // Per message: compared against names made once (no string built here).
  if (channel.compare(0, mocap_prefix_.size(), mocap_prefix_) != 0) return;
  enum { kNone, kMarg, kCommand, kFix } kind = kNone;
  if (channel.size() > 5 && channel.compare(channel.size() - 5, 5, "/MARG") == 0) kind = kMarg;
  else if (channel == command_channel_) kind = kCommand;
  else if (channel.size() > 4 && channel.compare(channel.size() - 4, 4, "/FIX") == 0 &&
           channel.find('/', mocap_prefix_.size()) == channel.size() - 4)
    kind = kFix;
  if (kind == kNone) return;
  if (auth_.enabled()) {  // what the node uses must carry the site key's MAC; the rest is not its business
    size_t n = 0;
    if (size < 0 || !auth_.Unwrap(channel, static_cast<const uint8_t*>(data), static_cast<size_t>(size), &n)) {
      log_.Warn("auth", std::string("dropped a message on ") + channel.substr(0, 128) + ": " +
                            link::VerdictName(auth_.last_verdict()));
      return;
    }
    size = static_cast<int>(n);
  }
  lcm::ReceiveBuffer rb{const_cast<void*>(data), static_cast<uint32_t>(size), WallUtime()};
  if (kind == kMarg) OnMarg(&rb, channel);
  else if (kind == kCommand) OnCommand(&rb, channel);
  else OnFix(&rb, channel);
}

void FusionNode::OnFix(const lcm::ReceiveBuffer* rb, const std::string& channel) {
  root_fix_t f;
  if (!DecodeLcm(&f, rb->data, static_cast<int>(rb->data_size))) {
    ++malformed_unknown_;
    return;
  }
  // MOCAP/<wearer>/FIX must carry that wearer: a fix on another wearer's channel is malformed.
  const size_t at = mocap_prefix_.size();
  if (channel.compare(at, std::string::npos, f.wearer + "/FIX") != 0) {
    ++fixes_mismatched_;
    return;
  }
  // Fixes never create a wearer: one is made by its sensors' samples.
  Wearer* w = Find(f.wearer, false);
  if (!w) return;
  if (f.utime < 0 || f.utime > kMaxSampleUtime) {
    ++w->fixes_rejected;
    return;
  }
  if (f.fix_type == root_fix_t::FIX_NONE || !std::isfinite(f.p_local[0]) || !std::isfinite(f.p_local[1]) ||
      !std::isfinite(f.p_local[2]))
    return;  // a lost fix: the root filter extrapolates, then reports the root lost
  const auto seg = SegmentFromIndex(f.antenna_segment);
  if (!seg) return;
  // Root = antenna - (the carrying segment's inboard end relative to the root) - R(q_seg) lever.
  const PostureOut p = w->tracker->Posture(f.utime, {0, 0, 0});
  const int i = static_cast<int>(*seg);
  const Vec3 root = positioning::RootFromAntenna({f.p_local[0], f.p_local[1], f.p_local[2]}, p.joints.inboard[i],
                                                 p.q_WS[i], {f.lever_arm[0], f.lever_arm[1], f.lever_arm[2]});
  Vec3 sigma{f.sigma_local[0], f.sigma_local[1], f.sigma_local[2]};
  for (int k = 0; k < 3; ++k)
    if (!(sigma[k] > 0)) sigma[k] = 5.0;  // unknown: an autonomous receiver's
  ++w->fixes;
  // The receiver's velocity, where it gives one (a Doppler velocity: 1-sigma by fix type, m/s).
  const double sv = f.fix_type == root_fix_t::FIX_RTK_FIXED || f.fix_type == root_fix_t::FIX_RTK_FLOAT ? 0.03
                    : f.fix_type == root_fix_t::FIX_DGPS                                                ? 0.08
                                                                                                         : 0.2;
  const Vec3 v_rx{f.v_local[0], f.v_local[1], f.v_local[2]};
  const bool accepted = w->root.AddFix(root, sigma, f.utime, SampleClock(*w), v_rx, {sv, sv, 1.5 * sv});
  if (!accepted) ++w->fixes_rejected;
  if (accepted && w->body_root) w->body_root->AddGroundFix(f.utime, root.z);
  w->have_fix = true;
  if (cfg_.velocity_aiding && accepted) {
    // The receiver's own (Doppler) velocity when it gives one, else the smoothed root's.
    const bool doppler = std::isfinite(f.v_local[0]) && std::isfinite(f.v_local[1]);
    const Vec3 v = doppler ? Vec3{f.v_local[0], f.v_local[1], f.v_local[2]} : w->root.At(f.utime).v_W;
    w->root_acc.AddVelocity(v, f.utime);
    w->tracker->SetLinearAcceleration(w->root_acc.At(f.utime));
  }
}

Vec3 FusionNode::RootOf(Wearer& w, int64_t now, double sigma[3], int8_t* state) {
  if (!w.have_fix) {
    for (int k = 0; k < 3; ++k) sigma[k] = NAN;
    *state = body_posture_t::ROOT_NONE;
    return {0, 0, 0};
  }
  const positioning::RootFilter::Out r = w.root.At(now);
  for (int k = 0; k < 3; ++k) sigma[k] = r.sigma[k];
  *state = static_cast<int8_t>(r.state);
  return r.p_W;
}

FusionNode::Wearer* FusionNode::Find(const std::string& name, bool create) {
  auto it = wearers_.find(name);
  if (it != wearers_.end()) return &it->second;
  if (!create) return nullptr;
  if (static_cast<int>(wearers_.size()) >= cfg_.max_wearers) {
    // Full: forget idle wearers first (at most every 100 ms: a flood of new names must not scan
    // the map per sample).
    if (last_expire_mono_ < 0 || MonoUtime() - last_expire_mono_ >= 100000) {
      last_expire_mono_ = MonoUtime();
      ExpireWearers();
    }
    if (static_cast<int>(wearers_.size()) >= cfg_.max_wearers) {
      ++wearers_refused_;
      return nullptr;
    }
  }
  Wearer w;
  w.name = name;
  TrackerParams tp;
  tp.attitude = cfg_.attitude;
  tp.stale_timeout = cfg_.stale_timeout;
  tp.predict_max = cfg_.posture_instant == "newest" ? cfg_.predict_max : 0.0;
  tp.declination = cfg_.declination_deg * M_PI / 180.0;
  w.tracker = std::make_unique<WearerTracker>(cfg_.DimensionsOf(name), tp);
  if (cfg_.root_source == "body") w.body_root = std::make_unique<BodyRoot>(w.tracker->body(), cfg_.body_root);
  const auto mounts = cfg_.wearer_mounts.find(name);
  if (mounts != cfg_.wearer_mounts.end())
    for (const auto& [seg, q] : mounts->second) w.tracker->SetKnownMounting(seg, q);
  const auto saved = restore_.find(name);
  if (saved != restore_.end()) {  // a restart: the alignment, biases and counters of before
    w.tracker->Restore(saved->second);
    w.auto_captured = saved->second.captured;
    restore_.erase(saved);
    ++wearers_restored_;
  }
  return &wearers_.emplace(name, std::move(w)).first->second;
}

void FusionNode::OnMarg(const lcm::ReceiveBuffer* rb, const std::string& channel) {
  // Never let anything escape into LCM: a bad message is counted and skipped.
  channels::SegmentChannel sc;
  if (!channels::ParseSegmentChannel(channel, &sc, cfg_.channel_prefix)) {
    ++malformed_unknown_;
    return;
  }
  const bool serve_all = cfg_.wearers.empty();
  marg_sample_t m;
  const bool decoded = DecodeLcm(&m, rb->data, static_cast<int>(rb->data_size));
  // A payload that contradicts its channel (wearer, segment) is malformed, and never makes a wearer.
  if (!decoded || m.wearer != sc.wearer || m.segment != static_cast<int8_t>(sc.segment)) {
    if (Wearer* known = Find(sc.wearer, false)) known->tracker->CountMalformed();
    else ++malformed_unknown_;
    return;
  }
  Wearer* w = Find(sc.wearer, serve_all);
  if (!w) return;  // not ours, or no room
  SegmentSample x;
  x.utime = m.utime;
  x.seq = m.seq;
  x.gyro = {m.gyro[0], m.gyro[1], m.gyro[2]};
  x.accel = {m.accel[0], m.accel[1], m.accel[2]};
  const bool mag_ok = !(m.flags & (marg_sample_t::FLAG_MAG_INVALID | marg_sample_t::FLAG_MAG_FLIPPED));
  x.mag = mag_ok ? Vec3{m.mag[0], m.mag[1], m.mag[2]} : Vec3{NAN, NAN, NAN};
  x.gyro_saturated = (m.flags & marg_sample_t::FLAG_GYRO_SATURATED) != 0;
  if (w->tracker->Add(sc.segment, x) != SampleResult::kAccepted) return;
  w->last_sample_mono = MonoUtime();
  if (w->sensor_ids[static_cast<int>(sc.segment)] != m.sensor_id) w->sensor_ids[static_cast<int>(sc.segment)] = m.sensor_id;
  // The samples' clock: the host's, unless they are far off it (a log played by lcm-logplayer, a
  // host without time sync); then the wearer is judged on the samples' own timeline. Only accepted
  // samples move it (a wild stamp is rejected by the tracker first).
  if (w->clock.Update(WallUtime(), m.utime)) ++clock_resyncs_;
  if (w->first_utime < 0) {
    w->first_utime = m.utime;
    w->first_mono = MonoUtime();
  }
  // Low latency: publish as soon as every live segment has a sample newer than the last posture
  // (one posture per sensor cycle), at most one per 0.8 posture period of sample time (the tick
  // still covers a wearer whose sensors stall). The posture is of one instant, the newest all
  // segments have reached: every segment interpolated to it.
  if (cfg_.publish_on_arrival) {
    const int64_t period = static_cast<int64_t>(1e6 / cfg_.rate_hz);
    const int64_t now = SampleClock(*w);
    const int64_t t = cfg_.posture_instant == "newest" ? w->tracker->NewestInstant(now) : w->tracker->CompleteInstant(now);
    if (t >= 0 && (w->last_instant < 0 || t - w->last_instant >= period * 4 / 5) && FreshSet(*w, now))
      PublishPosture(*w, WallUtime(), true);
  }
}

std::string FusionNode::SilentSegments(const std::string& name, const Wearer& w) const {
  const auto it = cfg_.wearer_segments.find(name);
  if (it == cfg_.wearer_segments.end()) return "";
  const int64_t now = SampleClock(w);
  const auto mounts = cfg_.wearer_mounts.find(name);
  std::string silent;
  for (const Segment seg : it->second) {
    if (mounts != cfg_.wearer_mounts.end() && mounts->second.count(seg)) continue;  // a capture leaves it alone
    const SegmentState st = w.tracker->StateOf(seg, now);
    if (st == SegmentState::kUntracked || st == SegmentState::kStale) silent += (silent.empty() ? "" : ", ") + std::string(SegmentName(seg));
  }
  return silent;
}

bool FusionNode::HasLiveSegment(const Wearer& w, int64_t now) const {
  for (int i = 0; i < body::kSegments; ++i) {
    const SegmentState st = w.tracker->StateOf(static_cast<Segment>(i), now);
    if (st != SegmentState::kUntracked && st != SegmentState::kStale) return true;
  }
  return false;
}

void FusionNode::ExpireWearers() {
  if (!(cfg_.wearer_timeout > 0)) return;
  const int64_t now = MonoUtime(), timeout = static_cast<int64_t>(cfg_.wearer_timeout * 1e6);
  for (auto it = wearers_.begin(); it != wearers_.end();) {
    const Wearer& w = it->second;
    if (w.configured || (w.last_sample_mono >= 0 && now - w.last_sample_mono < timeout)) {
      ++it;
      continue;
    }
    retired_ += w.tracker->counters();
    retired_fixes_ += w.fixes;
    retired_fixes_rejected_ += w.fixes_rejected;
    ++wearers_expired_;
    it = wearers_.erase(it);
  }
}

bool FusionNode::TakeCommandToken() {
  // A token bucket on the node's clock: max_commands_per_s, bursts of two seconds' worth.
  const double cap = 2 * cfg_.max_commands_per_s;
  const int64_t now = MonoUtime();
  if (command_tokens_ < 0) command_tokens_ = cap;
  else command_tokens_ = std::min(cap, command_tokens_ + 1e-6 * static_cast<double>(now - command_tokens_mono_) *
                                                             cfg_.max_commands_per_s);
  command_tokens_mono_ = now;
  if (command_tokens_ < 1) return false;
  command_tokens_ -= 1;
  return true;
}

bool FusionNode::FreshSet(const Wearer& w, int64_t now) const {
  int live = 0;
  for (int i = 0; i < body::kSegments; ++i) {
    const SegmentState st = w.tracker->StateOf(static_cast<Segment>(i), now);
    if (st == SegmentState::kUntracked || st == SegmentState::kStale) continue;
    ++live;
    if (w.tracker->segment_samples(static_cast<Segment>(i)) <= w.samples_at_last_posture[i]) return false;
  }
  return live > 0;
}

void FusionNode::OnCommand(const lcm::ReceiveBuffer* rb, const std::string&) {
  command_t c;
  if (!DecodeLcm(&c, rb->data, static_cast<int>(rb->data_size))) {
    ++malformed_unknown_;
    return;
  }
  if (!TakeCommandToken()) {
    ++commands_rate_limited_;
    return;
  }
  ++commands_;
  for (auto& [name, w] : wearers_) {
    if (!c.wearer.empty() && c.wearer != name) continue;
    // Every wearer: those with live sensors answer (a wearer heard of once is not a target).
    if (c.wearer.empty() && !HasLiveSegment(w, SampleClock(w))) continue;
    command_ack_t ack;
    ack.command_id = c.command_id;
    ack.node = cfg_.node_name;
    ack.wearer = name;
    ack.ok = true;
    double heading = 0;
    if (!c.argument.empty() &&
        (c.command == command_t::CMD_CAPTURE_REFERENCE_POSE || c.command == command_t::CMD_ALIGN_HEADING)) {
      try {
        heading = ParseDouble(c.argument, "heading") * M_PI / 180.0;
      } catch (const std::exception& e) {
        ack.ok = false;
        ack.message = e.what();
      }
    }
    if (ack.ok) {
      switch (c.command) {
        case command_t::CMD_CAPTURE_REFERENCE_POSE: {
          const std::string moving = w.tracker->Moving(cfg_.capture_max_rate_deg * M_PI / 180.0);
          if (!moving.empty()) {
            ++captures_refused_;
            ack.ok = false;
            ack.message = "refused: the wearer is moving (" + moving +
                          "); stand still in the reference pose and capture again";
            break;
          }
          const std::string silent = SilentSegments(name, w);
          if (!silent.empty()) {
            ++captures_refused_;
            ack.ok = false;
            ack.message = "refused: no live sensor on " + silent +
                          " (wearer." + name + ".segments); capture again when every sensor publishes";
            break;
          }
          ack.message = "reference pose captured for " + std::to_string(Capture(w, heading)) + " segments";
          break;
        }
        case command_t::CMD_ALIGN_HEADING:
          w.tracker->AlignHeading(heading);
          ack.message = "heading aligned";
          next_state_ = 0;
          break;
        case command_t::CMD_SAVE_STATE: {
          // Only to the configured file: a network command must not choose a path to write.
          std::string why;
          if (!c.argument.empty()) {
            ack.ok = false;
            ack.message = "refused: the state is saved to the configured state_file only (no argument)";
          } else if (cfg_.state_file.empty()) {
            ack.ok = false;
            ack.message = "no state_file configured";
          } else if (!SaveState(&why)) {
            ack.ok = false;
            ack.message = why;
          } else {
            ack.message = "state saved to " + cfg_.state_file;
          }
          break;
        }
        case command_t::CMD_RESET_FILTERS:
          w.tracker->ResetFilters();
          ack.message = "filters reset";
          break;
        default:
          continue;  // not for this process
      }
    }
    ack.utime = WallUtime();
    Publish(channels::CommandAck(cfg_.channel_prefix), ack);
  }
}

void FusionNode::PublishPostures(int64_t now) {
  const int64_t period = static_cast<int64_t>(1e6 / cfg_.rate_hz);
  for (auto& [name, w] : wearers_) {
    if (w.first_utime < 0) continue;  // nothing heard yet
    if (!HasLiveSegment(w, now - w.clock.offset())) continue;  // no live sensors: no postures (health says so)
    // With publishing on arrival the tick is the fallback: only when no complete set of samples
    // has come for 1.5 periods (a stalled or lost sensor).
    if (cfg_.publish_on_arrival && MonoUtime() - w.last_arrival_mono < period * 3 / 2) continue;
    PublishPosture(w, now, false);
  }
}

void FusionNode::PublishPosture(Wearer& w, int64_t wall, bool on_arrival) {
  const std::string& name = w.name;
  const int64_t now = wall - w.clock.offset();
  {
    if (cfg_.capture_after >= 0 && !w.auto_captured &&
        MonoUtime() - w.first_mono >= static_cast<int64_t>(cfg_.capture_after * 1e6)) {
      // Only while the wearer stands still with every listed sensor live; else at the first
      // posture when it does.
      if (w.tracker->Moving(cfg_.capture_max_rate_deg * M_PI / 180.0).empty() && SilentSegments(name, w).empty()) {
        Capture(w, cfg_.capture_heading_deg * M_PI / 180.0);
      } else if (!w.capture_waiting) {
        w.capture_waiting = true;
        ++captures_refused_;
      }
    }
    if (cfg_.velocity_aiding) w.tracker->SetLinearAcceleration(w.root_acc.At(now));  // zero once stale
    // The posture's instant: the newest every live segment has reached; from the tick (a sensor
    // stalls) the newest of any, the late segments held and marked by their age.
    int64_t instant = cfg_.posture_instant == "newest" ? w.tracker->NewestInstant(now) : w.tracker->CompleteInstant(now);
    if (!on_arrival && instant <= w.last_instant) instant = w.tracker->NewestInstant(now);
    if (instant < 0) return;
    instant = std::max(instant, w.last_instant);
    w.last_instant = instant;
    double root_sigma[3];
    int8_t root_state = 0;
    const Vec3 fix_root = RootOf(w, instant, root_sigma, &root_state);
    PostureOut p = w.tracker->PostureAt(instant, now, {0, 0, 0});
    if (!hinges_.empty() && !w.hinges_done && w.tracker->captured()) CollectHinges(w, p);
    // The root: from the legs (both tracked) corrected by the fixes, else the fixes' alone.
    Vec3 root = fix_root;
    int32_t flags = p.predicted ? body_posture_t::FLAG_PREDICTED : 0;
    bool placed = w.have_fix;
    const bool legs = [&] {
      for (Segment s : {Segment::kLeftThigh, Segment::kLeftShank, Segment::kLeftFoot, Segment::kRightThigh,
                        Segment::kRightShank, Segment::kRightFoot})
        if (p.state[static_cast<int>(s)] != SegmentState::kTracked) return false;
      return true;
    }();
    if (w.body_root && legs) {
      if (!w.body_root_live) w.body_root->Forget();  // (again) from the legs: placed anew by the fixes
      const bool fix_now = w.have_fix && (root_state == body_posture_t::ROOT_FIX || root_state == body_posture_t::ROOT_EXTRAPOLATED);
      const BodyRoot::Out b = w.body_root->Update(instant, p.q_WS, p.joints, w.tracker->AccelerationAt(Segment::kPelvis, instant),
                                                  fix_now ? fix_root : Vec3{NAN, NAN, NAN},
                                                  std::max(root_sigma[0], root_sigma[1]));
      root = b.p_W_root;
      if (b.replacements > w.root_replacements) {  // at most once per 2 s per wearer
        w.root_replacements = b.replacements;
        std::fprintf(stderr, "mocap-fusiond: %s: the root was beyond 1 m and 4 sigma from the fixes for 2 s: placed again (%lld times)\n",
                     name.c_str(), static_cast<long long>(b.replacements));
      }
      placed = true;  // over the site origin until the first fix (ROOT_NONE says so)
      if (!b.known) root_state = body_posture_t::ROOT_NONE;
      if (!cfg_.body_root.ground_from_fixes) root_sigma[2] = 0.03;  // the legs' kinematics on a known ground
      flags |= body_posture_t::FLAG_ROOT_FROM_BODY | (b.left_contact ? body_posture_t::FLAG_LEFT_CONTACT : 0) |
               (b.right_contact ? body_posture_t::FLAG_RIGHT_CONTACT : 0) | (b.flight ? body_posture_t::FLAG_FLIGHT : 0);
      w.body_root_live = true;
    } else {
      w.body_root_live = false;
    }
    for (int i = 0; i < body::kSegments; ++i) {
      p.joints.inboard[i] += root;
      p.joints.outboard[i] += root;
    }
    body_posture_t m;
    m.utime = p.newest_utime;
    m.seq = w.seq++;
    m.wearer = name;
    for (int i = 0; i < body::kSegments; ++i) {
      const Quat& q = p.q_WS[i];
      m.q_ws[i][0] = q.w, m.q_ws[i][1] = q.x, m.q_ws[i][2] = q.y, m.q_ws[i][3] = q.z;
      for (int k = 0; k < 3; ++k) {
        m.p_w_inboard[i][k] = p.joints.inboard[i][k];
        m.p_w_outboard[i][k] = p.joints.outboard[i][k];
      }
      m.segment_state[i] = static_cast<int8_t>(p.state[i]);
      m.segment_age_us[i] = static_cast<int32_t>(std::clamp<int64_t>(p.age_us[i], -1, INT32_MAX));
    }
    for (int k = 0; k < 3; ++k) {
      m.p_w_root[k] = placed ? root[k] : NAN;
      m.root_sigma[k] = root_sigma[k];
    }
    m.root_state = root_state;
    m.flags = flags;
    m.publish_utime = now;
    Publish(channels::Posture(name, cfg_.channel_prefix), m);
    if (cfg_.publish_orientations) PublishOrientations(w, p);
    // Latency: of postures that carry a sample not published before (a posture the tick repeats
    // for a wearer whose sensors have stopped is not a sample's latency).
    if (p.newest_utime > w.last_latency_utime) {
      w.last_latency_utime = p.newest_utime;
      const int64_t lat = m.publish_utime - p.newest_utime;
      w.latency_ms.push_back(1e-3f * static_cast<float>(lat));
      ++latency_hist_[static_cast<size_t>(std::clamp<int64_t>(lat / 10, 0, 5000))];
    }
    ++w.postures_in_period;
    ++postures_;
    for (int i = 0; i < body::kSegments; ++i) w.samples_at_last_posture[i] = w.tracker->segment_samples(static_cast<Segment>(i));
    w.last_publish_mono = MonoUtime();
    if (on_arrival) w.last_arrival_mono = w.last_publish_mono;
  }
}

int FusionNode::Capture(Wearer& w, double heading_rad) {
  const int n = w.tracker->CaptureReferencePose(heading_rad, cfg_.capture_posture);
  // A new alignment: the functional calibration starts again on it.
  w.hinges_done = false;
  w.hinge_g.clear();
  w.last_hinge_instant = -1;
  w.auto_captured = true;
  next_state_ = 0;  // saved at the next tick
  return n;
}

void FusionNode::CollectHinges(Wearer& w, const PostureOut& p) {
  w.hinge_g.resize(hinges_.size());
  // At most 50 pairs per second of posture time (a bound on what a wearer's buffers hold: 30 s,
  // 1500 pairs per hinge, whatever the posture rate).
  constexpr double kHingeRate = 50;
  if (w.last_hinge_instant >= 0 && p.newest_utime - w.last_hinge_instant < static_cast<int64_t>(1e6 / kHingeRate)) return;
  w.last_hinge_instant = p.newest_utime;
  const size_t need = static_cast<size_t>(cfg_.functional_calibration_seconds * kHingeRate);
  bool full = true;
  for (size_t i = 0; i < hinges_.size(); ++i) {
    const auto [a, b] = hinges_[i];
    if (p.state[static_cast<int>(a)] == SegmentState::kTracked && p.state[static_cast<int>(b)] == SegmentState::kTracked) {
      w.hinge_g[i][0].push_back(w.tracker->LastRate(a));
      w.hinge_g[i][1].push_back(w.tracker->LastRate(b));
    }
    full = full && w.hinge_g[i][0].size() >= need;
  }
  if (!full) return;
  std::string done;
  int aligned = 0;
  for (size_t i = 0; i < hinges_.size(); ++i) {
    const auto [a, b] = hinges_[i];
    body::HingeAxes h;
    if (w.tracker->AlignToHinge(a, b, w.hinge_g[i][0], w.hinge_g[i][1], &h)) {
      ++aligned;
      char m[160];
      std::snprintf(m, sizeof m, " %s-%s (fit %.3f rad/s, moved %.2f rad/s)", std::string(SegmentName(a)).c_str(),
                    std::string(SegmentName(b)).c_str(), h.rms, h.excitation);
      done += m;
    }
  }
  if (aligned == static_cast<int>(hinges_.size())) {
    w.hinges_done = true;
    ++hinge_calibrations_;
    next_state_ = 0;  // keep the refined alignment
    std::fprintf(stderr, "mocap-fusiond: %s: functional calibration of%s\n", w.name.c_str(), done.c_str());
  }
  // Not all identified (the joints barely moved): the older half goes, the newer is kept.
  for (auto& g : w.hinge_g)
    for (auto& v : g) v.erase(v.begin(), v.begin() + static_cast<long>(v.size() / 2));
}

void FusionNode::PublishOrientations(const Wearer& w, const PostureOut& p) {
  for (int i = 0; i < body::kSegments; ++i) {
    const Segment seg = static_cast<Segment>(i);
    const auto q_sensor = w.tracker->SensorOrientation(seg);
    if (!q_sensor || p.age_us[i] < 0 || p.state[i] == SegmentState::kUntracked) continue;
    // The filter's output at the segment's newest sample (the posture is of one instant; this is
    // each filter as it stands).
    segment_orientation_t o;
    o.utime = w.tracker->LastSampleUtime(seg);
    o.wearer = w.name;
    o.segment = static_cast<int8_t>(i);
    o.sensor_id = w.sensor_ids[i];
    const Quat q = w.tracker->SegmentOrientation(seg).value_or(p.q_WS[i]);
    o.q_ws[0] = q.w, o.q_ws[1] = q.x, o.q_ws[2] = q.y, o.q_ws[3] = q.z;
    o.q_wsensor[0] = q_sensor->w, o.q_wsensor[1] = q_sensor->x, o.q_wsensor[2] = q_sensor->y, o.q_wsensor[3] = q_sensor->z;
    const Vec3 b = w.tracker->GyroBias(seg);
    o.gyro_bias[0] = b.x, o.gyro_bias[1] = b.y, o.gyro_bias[2] = b.z;
    o.flags = static_cast<int32_t>(w.tracker->FilterFlags(seg));
    if (p.state[i] == SegmentState::kStale) o.flags |= segment_orientation_t::FLAG_STALE;
    Publish(channels::Orientation(w.name, seg, cfg_.channel_prefix), o);
  }
}

void FusionNode::PublishHealth(int64_t wall) {
  for (auto& [name, w] : wearers_) {
    const int64_t now = wall - w.clock.offset();
    const PostureOut p = w.tracker->Posture(now, {0, 0, 0});
    const TrackerCounters& c = w.tracker->counters();
    wearer_health_t h;
    h.utime = now;
    h.wearer = name;
    for (int i = 0; i < body::kSegments; ++i) {
      h.segment_state[i] = static_cast<int8_t>(p.state[i]);
      const int64_t n = w.tracker->segment_samples(static_cast<Segment>(i));
      h.segment_rate_hz[i] = static_cast<float>((n - w.samples_at_last_health[i]) / cfg_.health_period);
      w.samples_at_last_health[i] = n;
      h.segment_age_ms[i] = p.age_us[i] < 0 ? -1 : static_cast<int32_t>(std::min<int64_t>(p.age_us[i] / 1000, INT32_MAX));
    }
    h.samples_received = c.received;
    h.samples_lost = c.lost;
    h.samples_duplicate = c.duplicate;
    h.samples_out_of_order = c.out_of_order;
    h.samples_malformed = c.malformed;
    auto pct = [&](double q) -> double {
      if (w.latency_ms.empty()) return NAN;
      std::vector<float> v = w.latency_ms;
      const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
      std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
      return static_cast<double>(v[k]);
    };
    h.latency_p50_ms = static_cast<float>(pct(0.5));
    h.latency_p99_ms = static_cast<float>(pct(0.99));
    h.posture_rate_hz = static_cast<float>(w.postures_in_period / cfg_.health_period);
    double sg[3];
    int8_t rs = 0;
    RootOf(w, now, sg, &rs);
    h.root_state = rs;
    h.root_replacements = static_cast<int32_t>(std::min<int64_t>(w.root_replacements, INT32_MAX));
    Publish(channels::WearerHealth(name, cfg_.channel_prefix), h);
    w.postures_in_period = 0;
    w.latency_ms.clear();
  }
}

void FusionNode::PublishNodeStatus(int64_t wall) {
  const Totals t = totals();
  node_status_t n;
  n.utime = wall;
  n.node = cfg_.node_name;
  n.pid = sink_ ? 0 : static_cast<int32_t>(getpid());  // offline: deterministic output
  const bool trouble = t.receiver.kernel_drops > 0 || t.wearers_refused > 0 || t.receiver.partials_evicted > 0 ||
                       !state_error_.empty() || auth_.refused() > 0;
  n.state = trouble ? sensor_health_t::STATE_DEGRADED : sensor_health_t::STATE_OK;
  const std::pair<const char*, int64_t> counters[] = {
      {"samples_received", t.received},
      {"samples_lost", t.lost},
      {"samples_duplicate", t.duplicate},
      {"samples_out_of_order", t.out_of_order},
      {"malformed", t.malformed},
      {"seq_resyncs", t.seq_resyncs},
      {"sensor_restarts", t.sensor_restarts},
      {"postures", t.postures},
      {"fixes", t.fixes},
      {"fixes_rejected", t.fixes_rejected},
      {"fixes_mismatched", t.fixes_mismatched},
      {"wearers", t.wearers},
      {"wearers_refused", t.wearers_refused},
      {"wearers_expired", t.wearers_expired},
      {"commands", t.commands},
      {"commands_rate_limited", t.commands_rate_limited},
      {"clock_resyncs", t.clock_resyncs},
      {"datagrams", t.receiver.datagrams},
      {"datagrams_malformed", t.receiver.malformed},
      {"fragments_dropped", t.receiver.fragments_dropped},
      {"messages_incomplete", t.receiver.messages_incomplete},
      {"partials_evicted", t.receiver.partials_evicted},
      {"kernel_drops", t.receiver.kernel_drops},
      {"captures_refused", captures_refused_},
      {"wearers_restored", wearers_restored_},
      {"state_saves", state_saves_},
      {"state_save_errors", state_save_errors_},
      {"auth_valid", static_cast<int64_t>(auth_.counts().valid)},
      {"auth_missing", static_cast<int64_t>(auth_.counts().missing)},
      {"auth_bad_mac", static_cast<int64_t>(auth_.counts().bad_mac)},
      {"auth_replayed", static_cast<int64_t>(auth_.counts().replayed)},
      {"auth_too_many_senders", static_cast<int64_t>(auth_.counts().too_many_senders)},
  };
  for (const auto& [name, value] : counters) {
    n.counter_names.push_back(name);
    n.counter_values.push_back(value);
  }
  n.num_counters = static_cast<int32_t>(n.counter_names.size());
  n.last_error = state_error_;
  Publish(channels::NodeStatus(cfg_.node_name, cfg_.channel_prefix), n);
}

void FusionNode::Advance() {
  const int64_t period = static_cast<int64_t>(1e6 / cfg_.rate_hz);
  const int64_t health = static_cast<int64_t>(cfg_.health_period * 1e6);
  const int64_t now = MonoUtime();
  if (next_tick_ == 0) {
    next_tick_ = now + period;
    next_health_ = now + health;
  }
  if (now >= next_tick_) {
    PublishPostures(WallUtime());
    next_tick_ += period;
    if (now - next_tick_ > 10 * period) next_tick_ = now + period;  // fell far behind: resync
  }
  if (!cfg_.state_file.empty() && now >= next_state_) {
    std::string why;
    SaveState(&why);
    next_state_ = now + static_cast<int64_t>(cfg_.state_period * 1e6);
  }
  if (now >= next_health_) {
    ExpireWearers();
    PublishHealth(WallUtime());
    PublishNodeStatus(WallUtime());
    next_health_ += health;
    if (now - next_health_ > 10 * health) next_health_ = now + health;
  }
}

void FusionNode::Spin(double seconds) {
  const int64_t end = MonoUtime() + static_cast<int64_t>(seconds * 1e6);
  const io::UdpmReceiver::Handler deliver = [this](const std::string& ch, const uint8_t* data, int size) {
    Deliver(ch, data, size);
  };
  while (true) {
    Advance();
    const int64_t now = MonoUtime();
    if (now >= end) break;
    const int64_t wait_us = std::max<int64_t>(0, std::min({next_tick_, next_health_, end}) - now);
    const int wait_ms = static_cast<int>((wait_us + 999) / 1000);
    if (!receiver_) {
      lcm_.handleTimeout(wait_ms);
      continue;
    }
    pollfd pfd{receiver_->fd(), POLLIN, 0};
    if (poll(&pfd, 1, wait_ms) > 0) receiver_->Drain(deliver);
  }
}

int FusionNode::Run(const std::atomic<bool>& stop) {
  const int64_t start = MonoUtime();
  while (!stop) {
    if (cfg_.duration > 0 && MonoUtime() - start >= static_cast<int64_t>(cfg_.duration * 1e6)) break;
    Spin(0.1);
  }
  if (!cfg_.state_file.empty()) {
    std::string why;
    if (!SaveState(&why)) std::fprintf(stderr, "mocap-fusiond: %s\n", why.c_str());
  }
  PublishHealth(WallUtime());
  PublishNodeStatus(WallUtime());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// State file: "key = value" lines (see FusionConfig::KeysHelp, state_file).
//   format = mocap-fusiond-state-1
//   saved_utime = 1797000000000000
//   wearer.ann.captured = true
//   wearer.ann.heading = 0.5                  (rad)
//   wearer.ann.offset.pelvis = w x y z        (sensor-to-segment, the captured alignment)
//   wearer.ann.bias.pelvis = bx by bz sigma   (rad/s, the filter's gyro bias and its 1-sigma per axis)
//   wearer.ann.counters = received lost duplicate out_of_order malformed restarts resyncs sensor_restarts

namespace {
std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::vector<double> Numbers(const std::string& v, size_t n, const std::string& what) {
  std::istringstream in(v);
  std::vector<double> out;
  for (std::string t; in >> t;) out.push_back(NumberOrThrow(t, what));
  if (out.size() != n) throw std::invalid_argument(what + ": want " + std::to_string(n) + " numbers");
  return out;
}
}  // namespace

bool FusionNode::SaveState(std::string* why) {
  std::ostringstream o;
  o << "# mocap-fusiond state: restored at start (state_file)\nformat = mocap-fusiond-state-1\nsaved_utime = "
    << WallUtime() << "\n";
  auto put = [&](const std::string& name, const TrackerSnapshot& s) {
    const std::string w = "wearer." + name + ".";
    o << w << "captured = " << (s.captured ? "true" : "false") << "\n" << w << "heading = " << Num(s.heading) << "\n";
    for (int i = 0; i < body::kSegments; ++i) {
      const std::string seg(SegmentName(static_cast<Segment>(i)));
      if (s.captured && s.offsets[i])
        o << w << "offset." << seg << " = " << Num(s.offsets[i]->w) << " " << Num(s.offsets[i]->x) << " "
          << Num(s.offsets[i]->y) << " " << Num(s.offsets[i]->z) << "\n";
      if (s.bias[i])
        o << w << "bias." << seg << " = " << Num(s.bias[i]->bias.x) << " " << Num(s.bias[i]->bias.y) << " "
          << Num(s.bias[i]->bias.z) << " " << Num(s.bias[i]->sigma) << "\n";
    }
    const TrackerCounters& c = s.counters;
    o << w << "counters = " << c.received << " " << c.lost << " " << c.duplicate << " " << c.out_of_order << " "
      << c.malformed << " " << c.restarts << " " << c.resyncs << " " << c.sensor_restarts << "\n";
  };
  for (const auto& [name, w] : wearers_) put(name, w.tracker->Snapshot());
  for (const auto& [name, s] : restore_) put(name, s);  // saved before, not back yet: kept
  const std::string tmp = cfg_.state_file + ".tmp";
  try {
    io::WriteFile(tmp, o.str());
    if (std::rename(tmp.c_str(), cfg_.state_file.c_str()) != 0)
      throw std::runtime_error("cannot write " + cfg_.state_file + ": " + std::strerror(errno));
  } catch (const std::exception& e) {
    ++state_save_errors_;
    state_error_ = e.what();
    *why = e.what();
    return false;
  }
  ++state_saves_;
  state_error_.clear();
  return true;
}

void FusionNode::LoadState() {
  if (cfg_.state_file.empty()) return;
  std::string text;
  try {
    text = io::ReadFile(cfg_.state_file);
  } catch (const std::exception&) {
    return;  // none yet: a first start
  }
  // A damaged state file is reported and ignored: the node starts as without one.
  try {
    std::map<std::string, TrackerSnapshot> got;
    int64_t saved = -1;
    bool format = false;
    for (const auto& kv : ParseKeyValues(text, cfg_.state_file)) {
      const std::string what = kv.where + ": " + kv.key;
      if (kv.key == "format") {
        if (kv.value != "mocap-fusiond-state-1") throw std::invalid_argument(what + ": unknown format '" + kv.value + "'");
        format = true;
        continue;
      }
      if (kv.key == "saved_utime") {
        saved = IntegerOrThrow<int64_t>(kv.value, what);
        continue;
      }
      // wearer.<name>.<field>[.<segment>]
      const size_t a = kv.key.find('.'), b = kv.key.find('.', a + 1);
      if (kv.key.compare(0, a, "wearer") != 0 || b == std::string::npos) throw std::invalid_argument(what + ": unknown key");
      const std::string name = kv.key.substr(a + 1, b - a - 1), field = kv.key.substr(b + 1);
      if (!channels::IsValidWearerName(name)) throw std::invalid_argument(what + ": bad wearer name");
      TrackerSnapshot& s = got[name];
      const size_t dot = field.find('.');
      const std::string head = field.substr(0, dot), seg_name = dot == std::string::npos ? "" : field.substr(dot + 1);
      if (head == "captured") {
        s.captured = ParseBool(kv.value, what);
      } else if (head == "heading") {
        s.heading = NumberOrThrow(kv.value, what);
      } else if (head == "counters") {
        const auto v = Numbers(kv.value, 8, what);
        for (double x : v)
          if (!(x >= 0 && x <= 9e15)) throw std::invalid_argument(what + ": counters must be in 0..9e15");
        TrackerCounters& c = s.counters;
        c.received = static_cast<int64_t>(v[0]), c.lost = static_cast<int64_t>(v[1]), c.duplicate = static_cast<int64_t>(v[2]);
        c.out_of_order = static_cast<int64_t>(v[3]), c.malformed = static_cast<int64_t>(v[4]);
        c.restarts = static_cast<int64_t>(v[5]), c.resyncs = static_cast<int64_t>(v[6]);
        c.sensor_restarts = static_cast<int64_t>(v[7]);
      } else if (head == "offset" || head == "bias") {
        const auto seg = SegmentFromName(seg_name);
        if (!seg) throw std::invalid_argument(what + ": unknown segment '" + seg_name + "'");
        const auto v = Numbers(kv.value, 4, what);
        const int i = static_cast<int>(*seg);
        if (head == "offset") {
          const Quat q{v[0], v[1], v[2], v[3]};
          if (!(std::fabs(Norm(q) - 1) < 1e-6)) throw std::invalid_argument(what + ": not a unit quaternion");
          s.offsets[i] = q;
        } else {
          if (!(std::fabs(v[0]) < 1 && std::fabs(v[1]) < 1 && std::fabs(v[2]) < 1 && v[3] >= 0 && v[3] < 1))
            throw std::invalid_argument(what + ": not a gyro bias (rad/s)");
          s.bias[i] = TrackerSnapshot::Bias{{v[0], v[1], v[2]}, v[3]};
        }
      } else {
        throw std::invalid_argument(what + ": unknown key");
      }
    }
    if (!format) throw std::invalid_argument(cfg_.state_file + ": no format line");
    if (saved < 0) throw std::invalid_argument(cfg_.state_file + ": no saved_utime");
    const double age = 1e-6 * static_cast<double>(WallUtime() - saved);
    if (!(age <= cfg_.state_max_age)) {
      std::fprintf(stderr, "mocap-fusiond: %s is %.0f s old (state_max_age %.0f s): not restored\n",
                   cfg_.state_file.c_str(), age, cfg_.state_max_age);
      return;
    }
    for (auto& [name, s] : got)
      if (static_cast<int>(restore_.size()) < cfg_.max_wearers) restore_[name] = s;
    std::fprintf(stderr, "mocap-fusiond: %s: restoring %zu wearers saved %.1f s ago\n", cfg_.state_file.c_str(),
                 restore_.size(), age);
  } catch (const std::exception& e) {
    restore_.clear();
    ++state_save_errors_;
    state_error_ = std::string("state file not restored: ") + e.what();
    std::fprintf(stderr, "mocap-fusiond: %s\n", state_error_.c_str());
  }
}

FusionNode::Totals FusionNode::totals() const {
  Totals t;
  TrackerCounters c = retired_;
  t.fixes = retired_fixes_;
  t.fixes_rejected = retired_fixes_rejected_;
  for (const auto& [name, w] : wearers_) {
    c += w.tracker->counters();
    t.fixes += w.fixes;
    t.fixes_rejected += w.fixes_rejected;
  }
  t.received = c.received;
  t.lost = c.lost;
  t.duplicate = c.duplicate;
  t.out_of_order = c.out_of_order;
  t.malformed = c.malformed;
  t.seq_resyncs = c.resyncs;
  t.sensor_restarts = c.sensor_restarts;
  if (receiver_) t.receiver = receiver_->counters();
  t.malformed += malformed_unknown_ + t.receiver.malformed;
  t.wearers = static_cast<int64_t>(wearers_.size());
  t.wearers_refused = wearers_refused_;
  t.wearers_expired = wearers_expired_;
  t.fixes_mismatched = fixes_mismatched_;
  t.commands = commands_;
  t.commands_rate_limited = commands_rate_limited_;
  t.clock_resyncs = clock_resyncs_;
  t.postures = postures_;
  int64_t n = 0;
  for (int64_t c : latency_hist_) n += c;
  int64_t acc = 0;
  for (size_t i = 0; i < latency_hist_.size() && n > 0; ++i) {
    acc += latency_hist_[i];
    if (std::isnan(t.latency_p50_ms) && acc >= 0.5 * n) t.latency_p50_ms = 0.01 * (i + 0.5);
    if (acc >= 0.99 * n) {
      t.latency_p99_ms = 0.01 * (i + 0.5);
      break;
    }
  }
  return t;
}

}  // namespace mocap::fusion
