#pragma once
// A site and its wearers in one file (pure: parses text, plans processes; starts nothing).
//
// The file is "key = value" lines (# comments). Keys (README "Site configuration" has the full
// table and an example):
//   site.name, site.origin ('LAT LON H' | first), site.declination (deg), lcm_url, channel_prefix,
//   site.auth_key_file (the site key: every daemon signs and verifies, link/auth.h)
//   fusion.enable (true), fusion.<key>            any mocap-fusiond key
//   render.enable (false), render.args            mocap-render arguments (live: -l is added)
//   logger.enable (false), logger.file            record everything (logger.tool: auto = mocap-record on
//   logger.tool (auto)                            udpm://, else lcm-logger; or either by name)
//   wearer.<w>.height, .sex, .mass, wearer.<w>.length.<seg>, .hip_half_width, .shoulder_half_width, .foot_drop, .hip_drop
//   wearer.<w>.sensors                            'all' or segment names: the wearer's sensors
//   wearer.<w>.sensor.<seg>.<key>                 any mocap-sensord key for that sensor
//                                                 (source, serial.device, calibration, sensor_id, ...)
//   wearer.<w>.sensor_defaults.<key>              a mocap-sensord key for every sensor of the wearer
//   wearer.<w>.positioning.source                 gpsd | nmea | uwb | sim | none (none)
//   wearer.<w>.positioning.<key>                  any mocap-positiond key
//   wearer.<w>.sim.<key>                          a simulated wearer (sim.gait, sim.start, ...): given to
//                                                 its simulated sensors (sim.motion = wearer) and, with
//                                                 positioning.source = sim, its receiver (sim.path = wearer)
// Errors name the file, the line and the key.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace mocap::ops {

/// A key = value that came from the file, with where it came from ("site.conf:12: wearer.ann.height").
struct Setting {
  std::string key, value, where;
};

struct SensorConfig {
  std::string segment;
  std::vector<Setting> sets;  // mocap-sensord keys
};

struct WearerConfig {
  std::string name;
  std::vector<SensorConfig> sensors;  // in segment order
  std::string positioning_source = "none";
  std::vector<Setting> positioning_sets;  // mocap-positiond keys
  std::vector<Setting> body_sets;         // mocap-fusiond wearer.<w>.* keys (height, length.*, ...)
  std::vector<Setting> sim_sets;          // sim.* keys of a simulated wearer
  /// Where this wearer's fusion runs on a field site (mocap-launch --role): "body" (its body
  /// computer: postures go up) or "base" (its samples go up, fusiond at the base).
  std::string fusion_at = "base";
  std::string bridge_username, bridge_password_file;  // the body computer's broker credential
};

struct SiteConfig {
  std::string file;
  std::string name = "site";
  std::string origin;        // '' = each positioning daemon's own default
  std::string origin_where;  // "FILE:LINE: site.origin"
  double declination_deg = 0;
  bool declination_set = false;
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string channel_prefix;
  std::string auth_key_file, auth_where;  // site.auth_key_file: the site key, passed to every daemon
  /// The field: bridge.broker (HOST:PORT; empty = no bridges), bridge.cafile, the base's credential.
  std::string bridge_broker, bridge_cafile, bridge_base_username, bridge_base_password_file;
  bool fusion = true;
  std::vector<Setting> fusion_sets;
  bool render = false;
  std::string render_args = "--view map --png-dir render";
  bool logger = false;
  std::string logger_file = "site.lcmlog";
  std::string logger_tool = "auto";  // auto | mocap-record | lcm-logger
  std::vector<WearerConfig> wearers;  // in the order of first mention

  const WearerConfig* Find(const std::string& name) const;
};

/// Parses the text (file name for messages). Throws std::invalid_argument "FILE:LINE: KEY: why".
SiteConfig ParseSiteConfig(const std::string& text, const std::string& file);

/// One process to start.
struct ProcessSpec {
  std::string name;                     // "ann/pelvis", "ann/positiond", "fusiond", "render", "logger"
  std::vector<std::string> argv;        // argv[0] is the program (a path, or a name on PATH)
  std::map<std::string, std::string> origin;  // daemon key -> where in the site file it came from
  /// Stop order: stage 0 first (sensors, positioning), then 1 (fusion, renderer: they see the
  /// sources' last messages), then 2 (the logger: it records everything, final reports included).
  int stop_stage = 0;
  /// Added to argv when the process is restarted (the recorder: --append, so that a restarted
  /// recorder goes on with the same file instead of starting another).
  std::vector<std::string> restart_args;
  /// A channel the process publishes on at least every second (its health or node status): the
  /// supervisor's watchdog (SupervisorOptions::watchdog_s). "" = not watched.
  std::string health_channel;
  /// Started only once these channels have been Heard (the processes it feeds are listening: the
  /// samples a sensor publishes before fusion and the recorder listen would be lost), or after
  /// SupervisorOptions::start_gate_timeout_s. Empty = at once.
  std::vector<std::string> start_after_heard;
};

struct PlanOptions {
  std::string bin_dir;                  // where the mocap executables are ("" = on PATH)
  std::vector<std::string> only_wearers;  // empty = all
  bool fusion = true, render = false, logger = false;  // AND-ed with / OR-ed into the file's enables
  std::string lcm_url;                  // overrides the file's
  std::string out_dir;                  // relative output files (logger.file, render PNGs) go here
  /// sim.epoch for every simulated wearer that has none in the file (us since the Unix epoch; the
  /// launcher passes a moment just after start-up so all of a wearer's processes move in step,
  /// restarts included); 0 = none.
  int64_t sim_epoch_utime = 0;
  /// "" = the whole site on this machine (no bridge); "body" = one wearer's body computer (its
  /// sensors and positioning, its fusiond when fusion_at = body, mocap-bridge --role body);
  /// "base" = the base station (fusiond for the wearers with fusion_at = base, mocap-bridge --role
  /// base, the renderer and logger as configured). body and base need bridge.broker.
  std::string role;
};

/// The processes of the site (or of the listed wearers), in start order: logger, sensors,
/// positioning, fusion, renderer (stopped in the reverse stages). Throws std::invalid_argument for an unknown wearer.
std::vector<ProcessSpec> Plan(const SiteConfig& site, const PlanOptions& opt);

/// A shell-quoted command line.
std::string CommandLine(const std::vector<std::string>& argv);

/// Restart delay after `failures` consecutive failed runs: initial * 2^(failures-1), capped.
double RestartDelay(int failures, double initial_s, double max_s);

}  // namespace mocap::ops
