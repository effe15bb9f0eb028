#include "mocap/ops/sim_session.h"

#include <cmath>
#include <optional>
#include <queue>
#include <stdexcept>

#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/marg_raw_sample_t.hpp"
#include "mocap/marg_sample_t.hpp"
#include "sensord.h"

namespace mocap::ops {

struct SimSession::Sensor {
  Sensor(const sensord::Config& c, const sensor::Calibration& cal, const simulation::SimulatedWearer& wearer)
      : cfg(c), sampler(c, &wearer), calib(cal, true, &counters) {}
  sensord::Config cfg;
  sensord::SimSampler sampler;
  sensord::Counters counters;
  sensord::Calibrator calib;
  Segment segment{};
  std::string marg_channel, raw_channel;
  int64_t n = 0;
  int64_t Due(const SimSessionOptions& o) const {
    return o.epoch_utime + static_cast<int64_t>(std::llround((n + sampler.phase()) * 1e6 / o.rate_hz));
  }
};

namespace {
template <typename Msg>
void Encode(const Msg& m, std::vector<uint8_t>* out) {
  out->resize(static_cast<size_t>(m.getEncodedSize()));
  m.encode(out->data(), 0, static_cast<int>(out->size()));
}
}  // namespace

SimSession::SimSession(const SimSessionOptions& o) : opt_(o) {
  for (size_t wi = 0; wi < o.wearers.size(); ++wi) {
    std::optional<simulation::SimulatedWearer> wearer;  // one per wearer, built from its first sensor's keys
    for (int si = 0; si < kNumSegments; ++si) {
      const Segment s = *SegmentFromIndex(si);
      sensord::Config c;
      const std::string where = "sim session";
      c.Set("wearer", o.wearers[wi], where);
      c.Set("segment", std::string(SegmentName(s)), where);
      c.Set("rate_hz", std::to_string(o.rate_hz), where);
      c.Set("sim.motion", "wearer", where);
      c.Set("sim.gait", o.gait, where);
      c.Set("sim.stand", std::to_string(o.stand), where);
      c.Set("sim.transition", std::to_string(o.transition), where);
      c.Set("sim.gait_seconds", std::to_string(o.duration + 5), where);
      c.Set("sim.epoch", std::to_string(o.epoch_utime), where);
      c.Set("sim.seed", std::to_string(1000 * (wi + 1) + static_cast<int>(s)), where);
      c.Set("calibration", "sim-truth", where);
      c.sensor_id = o.wearers[wi] + "-" + std::string(SegmentName(s));
      c.Validate();
      sensor::Calibration cal = sensord::LoadCalibration(c, sensor::CountScale{});
      cal.sensor_id = c.sensor_id;
      calibrations_[c.sensor_id] = cal;
      if (!wearer) wearer.emplace(sensord::MakeSimulatedWearer(c));
      auto x = std::make_unique<Sensor>(c, cal, *wearer);
      x->segment = s;
      x->marg_channel = channels::Marg(o.wearers[wi], s);
      x->raw_channel = channels::Raw(o.wearers[wi], s);
      sensors_.push_back(std::move(x));
    }
  }
}

SimSession::~SimSession() = default;

bool SimSession::Next(io::LogEvent* ev) {
  if (!pending_.empty()) {
    *ev = std::move(pending_.back());
    pending_.pop_back();
    return true;
  }
  // The sensor whose next sample is due first (15 x wearers sensors: a linear scan is cheap).
  Sensor* next = nullptr;
  int64_t due = 0;
  for (auto& s : sensors_) {
    const int64_t d = s->Due(opt_);
    if (!next || d < due) next = s.get(), due = d;
  }
  const int64_t end = opt_.epoch_utime + static_cast<int64_t>(opt_.duration * 1e6);
  if (!next || due >= end) return false;
  const int64_t log_t = due + static_cast<int64_t>(opt_.log_delay_s * 1e6);
  // Events of this instant, handed out in the order pushed.
  auto push = [&](const std::string& channel, const auto& msg) {
    io::LogEvent e;
    e.timestamp = log_t;
    e.channel = channel;
    Encode(msg, &e.data);
    pending_.insert(pending_.begin(), std::move(e));
  };
  if (!captured_ && opt_.capture_at >= 0 && due >= opt_.epoch_utime + static_cast<int64_t>(opt_.capture_at * 1e6)) {
    captured_ = true;
    for (const auto& w : opt_.wearers) {
      command_t c;
      c.utime = log_t;
      c.command_id = 1;
      c.wearer = w;
      c.command = command_t::CMD_CAPTURE_REFERENCE_POSE;
      c.argument = "0";
      push(channels::Command(), c);
    }
    return Next(ev);
  }
  Sensor& s = *next;
  const double t = (due - opt_.epoch_utime) * 1e-6;
  sensord::Acquired a;
  a.raw = s.sampler.Sample(t);
  a.utime = due;
  const double dt = s.n == 0 ? 0.0 : 1.0 / opt_.rate_hz;
  const sensord::Calibrator::Out c = s.calib.Apply(a, dt);
  if (c.flip_detected_now) s.calib.ResetFlip();
  if (opt_.raw) {
    marg_raw_sample_t r;
    sensord::FillRaw(a, s.n, &r);
    r.sensor_id = s.cfg.sensor_id;
    r.wearer = s.cfg.wearer;
    r.segment = static_cast<int8_t>(s.segment);
    push(s.raw_channel, r);
  }
  if (opt_.marg) {
    marg_sample_t m;
    sensord::FillMarg(a, c, s.n, &m);
    m.sensor_id = s.cfg.sensor_id;
    m.wearer = s.cfg.wearer;
    m.segment = static_cast<int8_t>(s.segment);
    push(s.marg_channel, m);
  }
  ++s.n;
  return Next(ev);
}

int64_t SimSession::WriteLog(const SimSessionOptions& o, const std::string& path) {
  SimSession s(o);
  io::LcmLogWriter w(path);
  io::LogEvent ev;
  while (s.Next(&ev)) w.Write(ev.channel, ev.timestamp, ev.data.data(), ev.data.size());
  w.Close();
  return w.events();
}

}  // namespace mocap::ops
