#pragma once
// A simulated GNSS receiver on a walking wearer (pure, seeded: the same seed gives the same fixes).
// Truth: a walk at `speed` m/s around a circle of `radius` m whose centre is `centre_W` (NED),
// with stop-and-go (the speed modulated with a 20 s period). Error: white noise of `sigma_h`
// (per horizontal axis) and `sigma_v`, plus a Gauss-Markov part (`correlated_h`, time constant
// `tau_s`) like the slowly wandering error of a real DGPS receiver. Fixes are valid at k / rate and
// become available `latency_s` later; none are produced inside an outage.
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "mocap/common/quat.h"
#include "mocap/positioning/nmea.h"

namespace mocap::positioning {

struct FixSimulatorConfig {
  FixType type = FixType::kDgps;  // reported fix type
  double rate_hz = 5;             // 1..20
  double latency_s = 0.1;
  double sigma_h = 0.5, sigma_v = 1.0, correlated_h = 0.3, tau_s = 30;
  double sigma_vel = 0.05;        // Doppler velocity, white, per horizontal axis, m/s (x1.5 vertical)
  double speed = 1.4, radius = 30;
  Vec3 centre_W{0, 30, 0};
  struct Outage {
    double t0, t1;  // s
  };
  std::vector<Outage> outages;
  uint64_t seed = 1;
  /// Another truth than the circle (e.g. a SimulatedWearer's root), position and velocity at t, NED.
  std::function<Vec3(double)> trajectory, trajectory_velocity;
  /// Time of the first fix epoch, s (fixes are valid at k / rate_hz from here on).
  double t_first = 0;

  /// Presets: "dgps" (0.5 m white + 0.3 m correlated, 5 Hz, 0.1 s latency, velocity 0.05 m/s) or
  /// "rtk" (2 cm, 10 Hz, 50 ms latency, velocity 0.02 m/s). Throws std::invalid_argument on another name.
  static FixSimulatorConfig Preset(const std::string& name);
  /// Throws std::invalid_argument naming the sim.* key.
  void Validate() const;
};

struct SimulatedFix {
  double t_valid = 0, t_available = 0;  // s from the start
  Vec3 truth_W, p_W;                    // NED, m
  Vec3 v_W;                             // reported velocity (truth + Doppler noise), NED, m/s
  Vec3 sigma;                           // 1-sigma per axis, m
  FixType type = FixType::kDgps;
};

class FixSimulator {
 public:
  explicit FixSimulator(const FixSimulatorConfig& c);
  /// The truth trajectory at time t (s).
  Vec3 Truth(double t) const;
  Vec3 TruthVelocity(double t) const;
  /// The next fix (epochs inside an outage are skipped; they still advance the error process).
  SimulatedFix Next();
  const FixSimulatorConfig& config() const { return c_; }

 private:
  FixSimulatorConfig c_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> n_{0, 1}, nv_{0, 1};
  std::mt19937_64 rng_vel_;
  long k_ = 0;
  Vec3 bias_;
};

}  // namespace mocap::positioning
