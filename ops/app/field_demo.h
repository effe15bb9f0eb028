#pragma once
// mocap-demo --field: the demo's wearers as a field site on one machine. Each wearer's body
// computer is a network namespace running `mocap-launch --role body` (its sensors, positioning,
// fusion, a local recording and mocap-bridge), the base station another running `mocap-launch
// --role base` and mosquitto (TLS, a credential per body computer, the ACL), joined through a
// bridge as a radio network joins them, with loss on every body's link and LCM authentication
// on. Half-way the broker restarts; an intruder namespace on the same network tries spoofed LCM
// messages and the broker without, with wrong and with another wearer's credentials. The
// figures: postures published on the bodies and delivered at the base, body -> base latency,
// the broker's recovery, and every intrusion attempt with whether it was refused.
#include <atomic>
#include <functional>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "mocap/common/json.h"
#include "mocap/ops/field_network.h"
#include "mocap/ops/site_config.h"

namespace mocap::demo {

class FieldDemo {
 public:
  struct Options {
    std::string out, bin_dir, site_name = "demo-field";
    std::vector<std::string> wearers;
    double loss = 0.1;              // of every body's radio link, each way
    double restart_at_s = 0;        // since the wearers' epoch; 0 = no broker restart
    double broker_down_s = 1.0;     // how long the broker stays away
    double intrude_at_s = 0;        // since the epoch; 0 = no intruder
    double outage_at_s = 0;         // since the epoch: the last wearer's radio link goes silent (all
    double outage_s = 0;            // its packets lost) for this long; 0 = no outage
  };
  /// Builds the network, the credentials and the broker's files, starts the broker and moves the
  /// calling thread into the base station's namespace (call it before any thread is started).
  /// Throws std::runtime_error.
  explicit FieldDemo(Options o);
  ~FieldDemo();

  /// The site file's field keys (after the demo's own): broker, TLS, credentials, the site key,
  /// fusion on the bodies, and the wearers' common epoch.
  std::string SiteKeys(int64_t epoch_utime) const;
  /// The processes: the base's mocap-launch and one per body computer (in its namespace).
  std::vector<ops::ProcessSpec> Plan(const std::string& site_file, double seconds) const;
  const std::string& site_key_file() const { return cred_.site_key; }

  /// About every 100 ms from the supervisor's tick: the broker restart and the intruder, by the
  /// seconds since the epoch.
  void Tick(double since_epoch);
  /// A posture arrived at the base (the orchestrator listens there): for the recovery figure.
  void PostureAtBase(const std::string& wearer);

  /// After the run: the body logs (out/bodies/<w>/demo.lcmlog) and the base's (base_log) read
  /// back and every intrusion judged. Also the sensors' published and fusion's received counts as
  /// the bodies recorded them.
  void Analyze(const std::string& base_log, int64_t* samples_published, std::map<std::string, std::pair<int64_t, int64_t>>* fusion_rx);
  /// The "field" member of summary.json (after Analyze).
  void WriteJson(Json* j) const {
    if (write_) write_(j);
  }
  int intrusions() const { return intrusions_; }
  int intrusions_refused() const { return intrusions_refused_; }
  /// One line per figure on stdout.
  std::string Report() const { return report_; }

 private:
  void StartBroker();
  void StopBroker();
  void Intrude();
  Options o_;
  std::unique_ptr<ops::FieldNetwork> net_;
  ops::FieldCredentials cred_;
  pid_t broker_ = -1;
  int broker_restarts_ = 0;
  bool restarted_ = false, intruded_ = false, outage_started_ = false, outage_ended_ = false;
  int64_t outage_start_utime_ = 0, outage_end_utime_ = 0;
  double down_s_ = 0;
  std::mutex mu_;
  int64_t back_us_ = 0, stop_utime_ = 0, back_utime_ = 0;                         // the new broker accepts connections (steady clock)
  std::map<std::string, int64_t> first_after_;  // wearer -> first posture at the base after back_us_
  struct Attempt {
    std::string attempt, how;
    int rc = 0;           // mosquitto_pub's exit (MQTT attempts)
    std::string output;
  };
  std::vector<Attempt> attempts_;
  std::thread intruder_;
  std::string report_, outage_line_;
  std::function<void(Json*)> write_;
  int intrusions_ = 0, intrusions_refused_ = 0;
};

}  // namespace mocap::demo
