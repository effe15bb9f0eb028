#pragma once
// A simulated recording session, made as fast as it computes: the LCM events that mocap-sensord
// (sim.motion = wearer, calibration sim-truth) and a capture command would have put into an
// lcm-logger log, in time order. For replay tests, the replay benchmark and the load generator.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "mocap/io/lcm_log.h"
#include "mocap/sensor/calibration.h"

namespace mocap::ops {

struct SimSessionOptions {
  std::vector<std::string> wearers = {"ann"};
  std::string gait = "walk";     // walk | run | a BVH file (sim.gait)
  double duration = 10;          // s of samples from the epoch
  double rate_hz = 100;
  int64_t epoch_utime = 1767225600000000;  // t = 0 of the wearers' scripts (2026-01-01 UTC)
  double stand = 2, transition = 1;        // s (sim.stand, sim.transition)
  double capture_at = 1.5;       // s: CMD_CAPTURE_REFERENCE_POSE to every wearer (< 0: none)
  bool marg = true;              // calibrated samples on .../MARG
  bool raw = false;              // raw samples on .../RAW
  double log_delay_s = 0.0003;   // the logger's receive time after the sample's acquisition
};

class SimSession {
 public:
  /// Builds every sensor's simulated board (15 per wearer; sensor ids <wearer>-<segment>, seeds
  /// as mocap-launch gives them). Throws for a bad gait.
  explicit SimSession(const SimSessionOptions& options);
  ~SimSession();
  /// The next event in log time order; false after the last sample.
  bool Next(io::LogEvent* ev);
  /// The calibration each sensor's samples were calibrated with (sensor id -> calibration).
  const std::map<std::string, sensor::Calibration>& calibrations() const { return calibrations_; }
  /// Writes the whole session as an LCM log; returns the number of events.
  static int64_t WriteLog(const SimSessionOptions& options, const std::string& path);

 private:
  struct Sensor;
  SimSessionOptions opt_;
  std::vector<std::unique_ptr<Sensor>> sensors_;
  std::map<std::string, sensor::Calibration> calibrations_;
  std::vector<io::LogEvent> pending_;  // events of the current instant not handed out yet
  bool captured_ = false;
};

}  // namespace mocap::ops
