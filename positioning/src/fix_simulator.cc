#include "mocap/positioning/fix_simulator.h"

#include <cmath>
#include <stdexcept>

namespace mocap::positioning {

FixSimulatorConfig FixSimulatorConfig::Preset(const std::string& name) {
  FixSimulatorConfig c;
  if (name == "dgps") return c;
  if (name == "rtk") {
    c.type = FixType::kRtkFixed;
    c.rate_hz = 10;
    c.latency_s = 0.05;
    c.sigma_h = 0.02;
    c.sigma_v = 0.03;
    c.sigma_vel = 0.02;
    c.correlated_h = 0.005;
    return c;
  }
  throw std::invalid_argument("sim.profile: '" + name + "' is not dgps or rtk");
}

void FixSimulatorConfig::Validate() const {
  auto bad = [](const char* key, const char* why) { throw std::invalid_argument(std::string(key) + ": " + why); };
  if (!(rate_hz >= 1 && rate_hz <= 20)) bad("sim.rate_hz", "must be in 1..20");
  if (!(latency_s >= 0 && latency_s < 5)) bad("sim.latency", "must be in [0, 5) s");
  if (!(sigma_h >= 0) || !(sigma_v >= 0) || !(correlated_h >= 0)) bad("sim.sigma_h", "sigmas must be >= 0");
  if (!(tau_s > 0)) bad("sim.tau", "must be > 0");
  if (!(sigma_vel >= 0)) bad("sim.sigma_vel", "must be >= 0");
  if (!(speed >= 0 && speed < 50)) bad("sim.speed", "must be in [0, 50) m/s");
  if (!(radius > 0)) bad("sim.radius", "must be > 0");
  for (const auto& o : outages)
    if (!(o.t1 > o.t0)) bad("sim.outage", "wants t0 < t1");
}

FixSimulator::FixSimulator(const FixSimulatorConfig& c) : c_(c), rng_(c.seed), rng_vel_(c.seed * 2654435761ULL + 99) {
  c_.Validate();
  k_ = static_cast<long>(std::ceil(c_.t_first * c_.rate_hz - 1e-9));
}

namespace {
// Arc length walked by time t: speed modulated (stop-and-go) with a 20 s period.
double Arc(double v, double t) { return v * t - v * 3.0 / (2 * M_PI) * std::sin(2 * M_PI * t / 20.0); }
double ArcRate(double v, double t) { return v - v * 3.0 / 20.0 * std::cos(2 * M_PI * t / 20.0); }
}  // namespace

Vec3 FixSimulator::Truth(double t) const {
  if (c_.trajectory) return c_.trajectory(t);
  const double a = Arc(c_.speed, t) / c_.radius;
  // Starts at centre - (0, radius) heading north, counter-clockwise seen from above.
  return {c_.centre_W.x + c_.radius * std::sin(a), c_.centre_W.y - c_.radius * std::cos(a), c_.centre_W.z};
}

Vec3 FixSimulator::TruthVelocity(double t) const {
  if (c_.trajectory_velocity) return c_.trajectory_velocity(t);
  const double a = Arc(c_.speed, t) / c_.radius, v = ArcRate(c_.speed, t);
  return {v * std::cos(a), v * std::sin(a), 0};
}

SimulatedFix FixSimulator::Next() {
  while (true) {
    const double t = static_cast<double>(k_++) / c_.rate_hz;  // k_ may start > 0 (t_first)
    const double a = std::exp(-1.0 / (c_.rate_hz * c_.tau_s)), b = std::sqrt(1 - a * a);
    for (int i = 0; i < 3; ++i) bias_[i] = a * bias_[i] + b * c_.correlated_h * (i == 2 ? 1.5 : 1.0) * n_(rng_);
    SimulatedFix f;
    f.t_valid = t;
    f.t_available = t + c_.latency_s;
    f.truth_W = Truth(t);
    f.p_W = f.truth_W + bias_ + Vec3{c_.sigma_h * n_(rng_), c_.sigma_h * n_(rng_), c_.sigma_v * n_(rng_)};
    const double sh = std::hypot(c_.sigma_h, c_.correlated_h), sv = std::hypot(c_.sigma_v, 1.5 * c_.correlated_h);
    f.sigma = {sh, sh, sv};
    f.type = c_.type;
    // Doppler velocity: white noise, from its own stream (the positions stay those of the seed).
    f.v_W = TruthVelocity(t) + Vec3{c_.sigma_vel * nv_(rng_vel_), c_.sigma_vel * nv_(rng_vel_), 1.5 * c_.sigma_vel * nv_(rng_vel_)};
    bool out = false;
    for (const auto& o : c_.outages) out |= t >= o.t0 && t < o.t1;
    if (!out) return f;
  }
}

}  // namespace mocap::positioning
