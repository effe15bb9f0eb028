#include "mocap/common/lcm_decode.h"
#include "mocap/ops/replay.h"

#include <unistd.h>

#include <algorithm>
#include <memory>
#include <set>
#include <stdexcept>

#include "lcm_conversions.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/line_reader.h"
#include "mocap/marg_raw_sample_t.hpp"
#include "mocap/marg_sample_t.hpp"
#include "mocap/sensor/calibration.h"
#include "sensord.h"

namespace mocap::ops {

namespace {

class VirtualClock : public fusion::NodeClock {
 public:
  int64_t Wall() const override { return now; }
  int64_t Mono() const override { return now; }
  int64_t now = 0;
};

bool EndsWith(const std::string& s, const char* tail) {
  const size_t n = std::char_traits<char>::length(tail);
  return s.size() >= n && s.compare(s.size() - n, n, tail) == 0;
}

/// One raw sensor being recalibrated: mocap-sensord's calibrator with its flip detector.
struct RawSensor {
  RawSensor(const sensor::Calibration& cal) : calib(cal, true, &counters) {}
  sensord::Counters counters;
  sensord::Calibrator calib;
  int64_t last_seq = -1, last_utime = -1;
  std::string marg_channel;
  marg_sample_t m;
};

std::string CalibrationFileOf(const std::string& sensor_id, const ReplayOptions& o) {
  const auto it = o.calibration.find(sensor_id);
  if (it != o.calibration.end()) return it->second;
  if (!o.calibration_dir.empty()) {
    const std::string f = o.calibration_dir + "/" + sensor_id + ".cal";
    if (::access(f.c_str(), R_OK) == 0) return f;
  }
  return "";
}

}  // namespace

ReplayPlan PlanReplay(const std::string& path, const ReplayOptions& o) {
  io::LcmLogReader log(path);
  // The plan reads the log once and the replay again: a pipe would be empty the second time.
  if (log.size() < 0) throw std::runtime_error(path + ": not a file (a replay reads the log twice; save it first)");
  std::set<std::string> marg, raw;
  std::map<std::string, std::string> raw_sensor;  // RAW channel -> sensor id
  io::LogEvent ev;
  // The data only of RAW events whose channel's sensor id is not known yet.
  const auto want = [&](const std::string& ch) {
    return ch.size() > 4 && ch.compare(ch.size() - 4, 4, "/RAW") == 0 && !raw_sensor.count(ch);
  };
  while (true) {
    while (log.Next(&ev, want)) {
      channels::SegmentChannel sc;
      if (!channels::ParseSegmentChannel(ev.channel, &sc, o.fusion.channel_prefix)) continue;
      if (sc.kind == "MARG") marg.insert(ev.channel);
      if (sc.kind != "RAW" || raw_sensor.count(ev.channel)) continue;
      marg_raw_sample_t r;
      if (!DecodeLcm(&r, ev.data.data(), ev.data.size())) continue;
      raw.insert(ev.channel);
      raw_sensor[ev.channel] = r.sensor_id;
    }
    if (!log.damaged() || !o.resync || !log.Resync()) break;
  }
  ReplayPlan plan;
  plan.damage = log.damage();
  plan.marg_channels.assign(marg.begin(), marg.end());
  for (const auto& [ch, id] : raw_sensor) {
    const std::string marg_ch = ch.substr(0, ch.size() - 3) + "MARG";
    if (!o.use_raw && marg.count(marg_ch)) continue;
    const std::string file = CalibrationFileOf(id, o);
    if (file.empty())
      throw std::invalid_argument("sensor " + id + " (" + ch + ") has only raw samples" +
                                  (o.use_raw ? "" : " in the log") + ": give --calibration " + id +
                                  "=FILE or --calibration-dir DIR holding " + id + ".cal");
    plan.raw_sensor_calibration[id] = file;
    plan.raw_channels.push_back(ch);
    plan.marg_channels.erase(std::remove(plan.marg_channels.begin(), plan.marg_channels.end(), marg_ch),
                             plan.marg_channels.end());
  }
  return plan;
}

ReplayResult Replay(const std::string& path, const ReplayOptions& o) {
  o.fusion.Validate();
  const ReplayPlan plan = PlanReplay(path, o);
  std::map<std::string, sensor::Calibration> cals;
  for (const auto& [id, file] : plan.raw_sensor_calibration) {
    try {
      cals[id] = sensor::ParseCalibration(io::ReadFile(file), file);
    } catch (const std::exception& e) {
      throw std::invalid_argument(std::string("calibration of ") + id + ": " + e.what());
    }
  }
  const std::set<std::string> use_marg(plan.marg_channels.begin(), plan.marg_channels.end());
  const std::set<std::string> use_raw(plan.raw_channels.begin(), plan.raw_channels.end());
  std::map<std::string, std::unique_ptr<RawSensor>> raw_sensors;  // by RAW channel

  ReplayResult res;
  VirtualClock clock;
  fusion::FusionConfig fc = o.fusion;
  fc.lcm_url = "memq://";
  lcm::LCM lcm("memq://");  // the node's transport when live; offline everything goes through Deliver/sink
  fusion::FusionNode node(fc, &lcm, &clock);
  std::unique_ptr<io::LcmLogWriter> out;
  if (!o.posture_log.empty()) out = std::make_unique<io::LcmLogWriter>(o.posture_log);
  node.SetSink([&](const std::string& ch, const void* data, int n) {
    if (out) out->Write(ch, clock.now, data, static_cast<size_t>(n));
    if (!EndsWith(ch, "/POSTURE")) return;
    body_posture_t p;
    if (!DecodeLcm(&p, data, n)) return;
    ++res.postures;
    res.frames[p.wearer].push_back(fusion::ToPostureFrame(p));
  });

  const std::string& pre = o.fusion.channel_prefix;
  const std::string cmd_channel = channels::Command(pre);
  std::vector<uint8_t> buf;
  io::LcmLogReader log(path);
  io::LogEvent ev;
  auto copy = [&] {
    if (out) out->Write(ev.channel, ev.timestamp, ev.data.data(), ev.data.size());
  };
  while (true) {
    while (log.Next(&ev)) {
      ++res.events;
      if (res.first_utime == 0) res.first_utime = ev.timestamp;
      res.last_utime = std::max(res.last_utime, ev.timestamp);
      clock.now = std::max(clock.now, ev.timestamp);
      const int n = static_cast<int>(ev.data.size());
      if (EndsWith(ev.channel, "/MARG")) {
        if (use_marg.count(ev.channel)) {
          ++res.marg;
          node.Deliver(ev.channel, ev.data.data(), n);
        } else {
          ++res.other;
        }
      } else if (EndsWith(ev.channel, "/RAW")) {
        if (!use_raw.count(ev.channel)) {
          ++res.raw_ignored;
        } else {
          marg_raw_sample_t r;
          if (!DecodeLcm(&r, ev.data.data(), n) || !cals.count(r.sensor_id)) {
            ++res.undecodable_raw;
          } else {
            auto& rs = raw_sensors[ev.channel];
            if (!rs) {
              rs = std::make_unique<RawSensor>(cals.at(r.sensor_id));
              rs->marg_channel = ev.channel.substr(0, ev.channel.size() - 3) + "MARG";
              rs->m.sensor_id = r.sensor_id;
              rs->m.wearer = r.wearer;
              rs->m.segment = r.segment;
            }
            const sensord::Acquired a = sensord::FromRaw(r, rs->last_seq >= 0 && r.seq != rs->last_seq + 1);
            const double dt = rs->last_utime < 0 ? 0.0 : 1e-6 * static_cast<double>(r.utime - rs->last_utime);
            const sensord::Calibrator::Out c = rs->calib.Apply(a, dt);
            if (c.flip_detected_now) rs->calib.ResetFlip();  // mocap-sensord pulses set/reset (its default)
            rs->last_seq = r.seq;
            rs->last_utime = r.utime;
            marg_sample_t& m = rs->m;
            sensord::FillMarg(a, c, r.seq, &m);
            const int len = m.getEncodedSize();
            if (buf.size() < static_cast<size_t>(len)) buf.resize(static_cast<size_t>(len));
            m.encode(buf.data(), 0, len);
            ++res.raw;
            node.Deliver(rs->marg_channel, buf.data(), len);
          }
        }
      } else if (EndsWith(ev.channel, "/FIX")) {
        ++res.fixes;
        copy();
        node.Deliver(ev.channel, ev.data.data(), n);
      } else if (ev.channel == cmd_channel) {
        ++res.commands;
        copy();
        node.Deliver(ev.channel, ev.data.data(), n);
      } else {
        ++res.other;
        // The sensors' health, their reference orientations and the processes' status travel
        // with the postures; the old
        // postures, wearer health and acknowledgements are what this replay makes anew.
        channels::SegmentChannel sc;
        if ((channels::ParseSegmentChannel(ev.channel, &sc, pre) && (sc.kind == "HEALTH" || sc.kind == "REF")) ||
            ev.channel.rfind(pre + "MOCAP/NODE/", 0) == 0)
          copy();
      }
      node.Advance();
      if (o.progress && res.events % o.progress_every == 0) o.progress(log.offset(), log.size());
    }
    if (!log.damaged()) break;
    if (res.damage.empty()) res.damage = log.damage();
    if (!o.resync || !log.Resync()) break;
  }
  res.damage_skipped_bytes = log.skipped_bytes();
  node.Finish();
  res.totals = node.totals();
  if (out) out->Close();
  if (o.progress) o.progress(log.offset(), log.size());
  return res;
}

}  // namespace mocap::ops
