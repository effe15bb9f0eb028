#include "mocap/ops/site_config.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

#include "mocap/common/channels.h"
#include "mocap/common/key_value.h"
#include "mocap/common/segments.h"

namespace mocap::ops {

namespace {

bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

[[noreturn]] void Bad(const std::string& where, const std::string& why) { throw std::invalid_argument(where + ": " + why); }

WearerConfig& WearerOf(SiteConfig* site, const std::string& name, const std::string& where) {
  for (auto& w : site->wearers)
    if (w.name == name) return w;
  if (!channels::IsValidWearerName(name)) Bad(where, "wearer name '" + name + "' is not [A-Za-z0-9_-]{1,32}");
  site->wearers.push_back({});
  site->wearers.back().name = name;
  return site->wearers.back();
}

SensorConfig& SensorOf(WearerConfig* w, const std::string& segment, const std::string& where) {
  const auto seg = SegmentFromName(segment);
  if (!seg) Bad(where, "unknown segment '" + segment + "'");
  // Kept in segment order.
  auto it = std::find_if(w->sensors.begin(), w->sensors.end(),
                         [&](const SensorConfig& s) { return *SegmentFromName(s.segment) >= *seg; });
  if (it != w->sensors.end() && it->segment == segment) return *it;
  return *w->sensors.insert(it, {segment, {}});
}

std::string Join(const std::string& dir, const std::string& file) {
  if (dir.empty() || file.empty() || file[0] == '/') return file;
  return dir + "/" + file;
}

}  // namespace

const WearerConfig* SiteConfig::Find(const std::string& name) const {
  for (const auto& w : wearers)
    if (w.name == name) return &w;
  return nullptr;
}

SiteConfig ParseSiteConfig(const std::string& text, const std::string& file) {
  SiteConfig site;
  site.file = file;
  std::map<std::string, std::vector<Setting>> defaults;  // wearer -> sensor_defaults
  for (const auto& kv : ParseKeyValues(text, file)) {
    const std::string& k = kv.key;
    const std::string& v = kv.value;
    const std::string w = kv.where + ": " + k;  // "FILE:LINE: KEY"
    if (k == "site.name") site.name = v;
    else if (k == "site.origin") site.origin = v, site.origin_where = w;
    else if (k == "site.declination") {
      site.declination_deg = ParseDouble(v, w);
      if (!(std::abs(site.declination_deg) <= 90)) Bad(w, "want -90..90 deg");
      site.declination_set = true;
    } else if (k == "lcm_url") site.lcm_url = v;
    else if (k == "channel_prefix") site.channel_prefix = v;
    else if (k == "site.auth_key_file") site.auth_key_file = v, site.auth_where = w;
    else if (k == "bridge.broker") site.bridge_broker = v;
    else if (k == "bridge.cafile") site.bridge_cafile = v;
    else if (k == "bridge.base.username") site.bridge_base_username = v;
    else if (k == "bridge.base.password_file") site.bridge_base_password_file = v;
    else if (k == "fusion.enable") site.fusion = ParseBool(v, w);
    else if (StartsWith(k, "fusion.") && k.size() > 7) site.fusion_sets.push_back({k.substr(7), v, w});
    else if (k == "render.enable") site.render = ParseBool(v, w);
    else if (k == "render.args") site.render_args = v;
    else if (k == "logger.enable") site.logger = ParseBool(v, w);
    else if (k == "logger.file") site.logger_file = v;
    else if (k == "logger.tool") {
      if (v != "auto" && v != "mocap-record" && v != "lcm-logger") Bad(w, "want auto, mocap-record or lcm-logger");
      site.logger_tool = v;
    }
    else if (StartsWith(k, "wearer.")) {
      const size_t dot = k.find('.', 7);
      if (dot == std::string::npos || dot + 1 >= k.size()) Bad(w, "want wearer.<name>.<key>");
      const std::string name = k.substr(7, dot - 7), rest = k.substr(dot + 1);
      WearerConfig& wc = WearerOf(&site, name, w);
      if (rest == "sensors") {
        std::istringstream in(v);
        std::vector<std::string> segs;
        for (std::string s; in >> s;) segs.push_back(s);
        if (segs.size() == 1 && segs[0] == "all") {
          segs.clear();
          for (int i = 0; i < kNumSegments; ++i) segs.emplace_back(SegmentName(static_cast<Segment>(i)));
        }
        if (segs.empty()) Bad(w, "want 'all' or segment names");
        for (const auto& s : segs) SensorOf(&wc, s, w);
      } else if (StartsWith(rest, "sensor.")) {
        const size_t d2 = rest.find('.', 7);
        if (d2 == std::string::npos || d2 + 1 >= rest.size()) Bad(w, "want wearer.<name>.sensor.<segment>.<key>");
        SensorOf(&wc, rest.substr(7, d2 - 7), w).sets.push_back({rest.substr(d2 + 1), v, w});
      } else if (StartsWith(rest, "sensor_defaults.") && rest.size() > 16) {
        defaults[name].push_back({rest.substr(16), v, w});
      } else if (rest == "positioning.source") {
        if (v != "gpsd" && v != "nmea" && v != "uwb" && v != "sim" && v != "none")
          Bad(w, "'" + v + "' is not gpsd, nmea, uwb, sim or none");
        wc.positioning_source = v;
      } else if (StartsWith(rest, "positioning.") && rest.size() > 12) {
        wc.positioning_sets.push_back({rest.substr(12), v, w});
      } else if (rest == "fusion_at") {
        if (v != "body" && v != "base") Bad(w, "'" + v + "' is not body or base");
        wc.fusion_at = v;
      } else if (rest == "bridge.username") {
        wc.bridge_username = v;
      } else if (rest == "bridge.password_file") {
        wc.bridge_password_file = v;
      } else if (StartsWith(rest, "sim.") && rest.size() > 4) {
        wc.sim_sets.push_back({rest, v, w});
      } else if (rest == "height" || rest == "mass" || rest == "sex" || StartsWith(rest, "length.") || rest == "hip_half_width" ||
                 rest == "shoulder_half_width" || rest == "foot_drop" || rest == "hip_drop" || StartsWith(rest, "mount.")) {
        if (rest == "sex") {
          if (v != "female" && v != "male" && v != "unspecified") Bad(w, "'" + v + "' is not female, male or unspecified");
        } else if (!StartsWith(rest, "mount.")) {
          ParseDouble(v, w);  // a mounting is checked by fusiond's own key check
        }
        wc.body_sets.push_back({k, v, w});
      } else {
        Bad(w, "unknown key (wearer keys: sensors, sensor.<segment>.<key>, sensor_defaults.<key>, positioning.source, "
               "positioning.<key>, fusion_at, bridge.username, bridge.password_file, sim.<key>, height, sex, mass, length.<segment>, hip_half_width, shoulder_half_width, foot_drop, hip_drop, "
               "mount.<segment>)");
      }
    } else {
      Bad(w, "unknown key (see the README's site configuration)");
    }
  }
  for (auto& wc : site.wearers) {
    if (wc.sensors.empty()) Bad(file + ": wearer." + wc.name + ".sensors", "wearer " + wc.name + " has no sensors");
    const auto& d = defaults[wc.name];
    for (auto& s : wc.sensors) s.sets.insert(s.sets.begin(), d.begin(), d.end());
  }
  for (const auto& [name, d] : defaults)
    if (!site.Find(name)) Bad(d.front().where, "wearer " + name + " has no sensors");
  if (site.wearers.empty()) Bad(file, "no wearers (wearer.<name>.sensors = all)");
  return site;
}

std::vector<ProcessSpec> Plan(const SiteConfig& site, const PlanOptions& opt) {
  for (const auto& n : opt.only_wearers)
    if (!site.Find(n)) throw std::invalid_argument("no wearer '" + n + "' in " + site.file);
  if (!opt.role.empty() && opt.role != "body" && opt.role != "base")
    throw std::invalid_argument("role: body or base, got '" + opt.role + "'");
  if (!opt.role.empty() && site.bridge_broker.empty())
    throw std::invalid_argument(site.file + ": bridge.broker: a field site (--role " + opt.role + ") needs the broker's HOST:PORT");
  if (opt.role == "body" && opt.only_wearers.size() != 1)
    throw std::invalid_argument("--role body: a body computer carries one wearer (give -w WEARER)");
  const bool body_role = opt.role == "body", base_role = opt.role == "base";
  const std::string url = opt.lcm_url.empty() ? site.lcm_url : opt.lcm_url;
  auto bin = [&](const std::string& b) { return opt.bin_dir.empty() ? b : opt.bin_dir + "/" + b; };
  auto selected = [&](const WearerConfig& w) {
    return opt.only_wearers.empty() ||
           std::find(opt.only_wearers.begin(), opt.only_wearers.end(), w.name) != opt.only_wearers.end();
  };
  auto add_set = [](ProcessSpec* p, const std::string& key, const std::string& value, const std::string& where) {
    p->argv.push_back("--set");
    p->argv.push_back(key + "=" + value);
    if (!where.empty()) p->origin[key] = where;
  };
  std::vector<ProcessSpec> out;
  if ((site.logger && !body_role) || opt.logger) {
    ProcessSpec p;
    p.name = "logger";
    // mocap-record reads udpm:// with recvmmsg and keeps up where lcm-logger drops; lcm-logger
    // records any provider.
    const bool udpm = url.rfind("udpm://", 0) == 0;
    const std::string tool = site.logger_tool == "auto" ? (udpm ? "mocap-record" : "lcm-logger") : site.logger_tool;
    if (tool == "mocap-record" && !udpm)
      throw std::invalid_argument("logger.tool: mocap-record records udpm:// only, the site's URL is " + url);
    // Never truncate a recording: mocap-record takes the next free numbered name when the file
    // exists and appends to its own file when restarted; lcm-logger numbers its files (--increment).
    if (tool == "mocap-record") {
      p.argv = {bin("mocap-record"), "--lcm-url", url, "--quiet"};
      if (!site.auth_key_file.empty()) p.argv.insert(p.argv.end(), {"--key", site.auth_key_file});  // its status is signed
      // A body computer's recorder has a name of its own: the base's group hears every body's.
      const std::string node = body_role ? "record-" + opt.only_wearers[0] : "record";
      if (body_role) p.argv.insert(p.argv.end(), {"--node-name", node});
      p.argv.push_back(Join(opt.out_dir, site.logger_file));
      p.restart_args = {"--append"};
      p.health_channel = channels::NodeStatus(node);
    } else {
      p.argv = {"lcm-logger", "--lcm-url=" + url, "--increment", "--quiet", Join(opt.out_dir, site.logger_file)};
    }
    p.stop_stage = 2;
    out.push_back(p);
  }
  auto has_sim_key = [](const WearerConfig& w, const std::string& key) {
    for (const auto& x : w.sim_sets)
      if (x.key == key) return true;
    return false;
  };
  auto add_sim = [&](ProcessSpec* p, const WearerConfig& w) {
    if (opt.sim_epoch_utime > 0 && !has_sim_key(w, "sim.epoch"))
      add_set(p, "sim.epoch", std::to_string(opt.sim_epoch_utime), "");
    for (const auto& x : w.sim_sets) add_set(p, x.key, x.value, x.where);
  };
  for (size_t wi = 0; wi < site.wearers.size() && !base_role; ++wi) {
    const WearerConfig& w = site.wearers[wi];
    if (!selected(w)) continue;
    for (const auto& s : w.sensors) {
      ProcessSpec p;
      p.name = w.name + "/" + s.segment;
      p.argv = {bin("mocap-sensord"), "--lcm-url", url, "--wearer", w.name, "--segment", s.segment, "--log-level", "warn"};
      if (!site.channel_prefix.empty()) add_set(&p, "channel_prefix", site.channel_prefix, "");
      if (!site.auth_key_file.empty()) add_set(&p, "auth_key_file", site.auth_key_file, site.auth_where);
      if (site.declination_set) add_set(&p, "sim.field_declination", std::to_string(site.declination_deg), "site.declination");
      // A board of its own per simulated sensor (the file may still set sim.seed).
      add_set(&p, "sim.seed", std::to_string(1000 * (wi + 1) + static_cast<int>(*SegmentFromName(s.segment))), "");
      if (!w.sim_sets.empty()) {
        add_set(&p, "sim.motion", "wearer", "");
        add_sim(&p, w);
      }
      for (const auto& x : s.sets) add_set(&p, x.key, x.value, x.where);
      p.health_channel = channels::SensorHealth(w.name, *SegmentFromName(s.segment), site.channel_prefix);
      out.push_back(p);
    }
  }
  for (const auto& w : site.wearers) {
    if (!selected(w) || w.positioning_source == "none" || base_role) continue;
    ProcessSpec p;
    p.name = w.name + "/positiond";
    p.argv = {bin("mocap-positiond"), "--lcm-url", url, "--wearer", w.name, "--source", w.positioning_source};
    if (!site.channel_prefix.empty()) add_set(&p, "channel_prefix", site.channel_prefix, "");
    if (!site.auth_key_file.empty()) add_set(&p, "auth_key_file", site.auth_key_file, site.auth_where);
    if (!site.origin.empty()) add_set(&p, "site.origin", site.origin, site.origin_where);
    if (w.positioning_source == "sim" && !w.sim_sets.empty()) {
      add_set(&p, "sim.path", "wearer", "");
      add_sim(&p, w);
    }
    for (const auto& x : w.positioning_sets) add_set(&p, x.key, x.value, x.where);
    p.health_channel = channels::NodeStatus("positiond-" + w.name, site.channel_prefix);
    out.push_back(p);
  }
  // Where each wearer's fusion runs: everywhere on one machine; on a body computer for its wearer
  // when fusion_at = body; at the base for the others.
  auto fused_here = [&](const WearerConfig& w) {
    if (!selected(w)) return false;
    if (body_role) return w.fusion_at == "body";
    if (base_role) return w.fusion_at == "base";
    return true;
  };
  bool any_fused = false;
  for (const auto& w : site.wearers) any_fused = any_fused || fused_here(w);
  if (site.fusion && opt.fusion && any_fused) {
    ProcessSpec p;
    p.name = "fusiond";
    p.stop_stage = 1;
    p.argv = {bin("mocap-fusiond"), "--lcm-url", url};
    std::string names;
    for (const auto& w : site.wearers)
      if (fused_here(w)) names += (names.empty() ? "" : " ") + w.name;
    add_set(&p, "wearers", names, "");
    if (!site.channel_prefix.empty()) add_set(&p, "channel_prefix", site.channel_prefix, "");
    if (!site.auth_key_file.empty()) add_set(&p, "auth_key_file", site.auth_key_file, site.auth_where);
    if (site.declination_set) add_set(&p, "declination", std::to_string(site.declination_deg), "site.declination");
    for (const auto& w : site.wearers)
      if (fused_here(w)) {
        for (const auto& x : w.body_sets) add_set(&p, x.key, x.value, x.where);
        // the segments it wears sensors on: a capture waits for every one of them
        std::string segs;
        for (const auto& sc : w.sensors) segs += (segs.empty() ? "" : " ") + sc.segment;
        if (!segs.empty()) add_set(&p, "wearer." + w.name + ".segments", segs, "");
      }
    for (const auto& x : site.fusion_sets) add_set(&p, x.key, x.value, x.where);
    // A body computer's fusiond has a name of its own: the base's group hears every body's status.
    const std::string node = body_role ? "fusiond-" + opt.only_wearers[0] : "fusiond";
    if (body_role) add_set(&p, "node_name", node, "");
    p.health_channel = channels::NodeStatus(node, site.channel_prefix);
    out.push_back(p);
  }
  if (!opt.role.empty()) {
    // The link to the broker: a body computer's own channels up, its commands down; or the base.
    ProcessSpec p;
    p.stop_stage = 1;
    p.argv = {bin("mocap-bridge"), "--role", opt.role, "--site", site.name, "--lcm-url", url, "--broker", site.bridge_broker};
    if (!site.channel_prefix.empty()) p.argv.insert(p.argv.end(), {"--prefix", site.channel_prefix});
    if (!site.bridge_cafile.empty()) p.argv.insert(p.argv.end(), {"--cafile", site.bridge_cafile});
    if (!site.auth_key_file.empty()) p.argv.insert(p.argv.end(), {"--key", site.auth_key_file});  // forwards only what is signed
    if (body_role) {
      const WearerConfig& w = *site.Find(opt.only_wearers[0]);
      p.name = "bridge-" + w.name;
      p.argv.insert(p.argv.end(), {"--wearer", w.name, "--up", w.fusion_at == "body" ? "state,control" : "state,control,stream"});
      if (!w.bridge_username.empty()) p.argv.insert(p.argv.end(), {"--username", w.bridge_username});
      if (!w.bridge_password_file.empty()) p.argv.insert(p.argv.end(), {"--password-file", w.bridge_password_file});
      p.health_channel = channels::NodeStatus("bridge-body-" + w.name, site.channel_prefix);
    } else {
      p.name = "bridge-base";
      if (!site.bridge_base_username.empty()) p.argv.insert(p.argv.end(), {"--username", site.bridge_base_username});
      if (!site.bridge_base_password_file.empty())
        p.argv.insert(p.argv.end(), {"--password-file", site.bridge_base_password_file});
      p.health_channel = channels::NodeStatus("bridge-base", site.channel_prefix);
    }
    out.push_back(p);
  }
  if ((site.render && !body_role) || opt.render) {
    ProcessSpec p;
    p.name = "render";
    p.stop_stage = 1;
    p.argv = {bin("mocap-render"), "--lcm-url", url};
    if (!site.channel_prefix.empty()) p.argv.insert(p.argv.end(), {"--prefix", site.channel_prefix});
    if (!site.auth_key_file.empty()) p.argv.insert(p.argv.end(), {"--key", site.auth_key_file});  // draws only what is signed
    std::istringstream in(site.render_args);
    for (std::string a; in >> a;) {
      // Relative output paths (after --png, --png-dir, --mp4) go to the output folder.
      const std::string prev = p.argv.back();
      p.argv.push_back(prev == "--png" || prev == "--png-dir" || prev == "--mp4" ? Join(opt.out_dir, a) : a);
    }
    out.push_back(p);
  }
  // The sources start once their consumers listen: the local fusiond and the recorder (each
  // publishes its MOCAP/NODE status from its first second), so that no sample is published to
  // nobody at start-up (mocap-launch and mocap-demo hear them; other providers than udpm://: no gate).
  std::vector<std::string> consumers;
  for (const auto& p : out)
    if (p.name == "fusiond" || (p.name == "logger" && p.argv[0].find("mocap-record") != std::string::npos))
      consumers.push_back(p.health_channel);
  for (auto& p : out)
    if (p.name != "fusiond" && p.name != "logger" && p.name != "render") p.start_after_heard = consumers;
  return out;
}

std::string CommandLine(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) {
    if (!s.empty()) s += ' ';
    const bool plain = !a.empty() && a.find_first_not_of(
                                         "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-./=:,+@%") ==
                                         std::string::npos;
    if (plain) {
      s += a;
      continue;
    }
    s += '\'';
    for (char c : a) s += c == '\'' ? std::string("'\\''") : std::string(1, c);
    s += '\'';
  }
  return s;
}

double RestartDelay(int failures, double initial_s, double max_s) {
  if (failures <= 0) return 0;
  return std::min(max_s, initial_s * std::pow(2.0, std::min(failures - 1, 30)));
}

}  // namespace mocap::ops
