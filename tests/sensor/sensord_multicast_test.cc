// mocap-sensord (and with it mocap-fusiond and mocap-cmd) over real udpm:// multicast. ctest runs this binary inside a private network
// namespace with a loopback multicast route (tests/CMakeLists.txt: unshare -n ...), so nothing can
// leave the machine; it refuses to run anywhere else.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <map>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "mocap/io/clock.h"
#include "mocap/io/netns.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/node_status_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/quat.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/positioning/fix_simulator.h"
#include "mocap/root_fix_t.hpp"
#include "mocap/sensor_health_t.hpp"

namespace {

using namespace std::chrono_literals;


struct Rx {
  std::vector<mocap::marg_sample_t> samples;
  std::vector<mocap::sensor_health_t> health;
  std::vector<int64_t> rx_utime;
  void Marg(const lcm::ReceiveBuffer* rb, const std::string&, const mocap::marg_sample_t* m) {
    samples.push_back(*m);
    rx_utime.push_back(rb->recv_utime);
  }
  void Health(const lcm::ReceiveBuffer*, const std::string&, const mocap::sensor_health_t* h) { health.push_back(*h); }
};

void RunAt(double rate, double seconds, int port) {
  const std::string url = "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0&recv_buf_size=4194304";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  Rx rx;
  // A deep queue: a loaded CI machine may stall this process for more than LCM's default 30 messages.
  lcm.subscribe("MCAST/MOCAP/mc/l_shank/MARG", &Rx::Marg, &rx)->setQueueCapacity(20000);
  lcm.subscribe("MCAST/MOCAP/mc/l_shank/HEALTH", &Rx::Health, &rx);
  // On a shared epoch the simulated board stamps each sample with its scheduled instant
  // (epoch + n / rate): the rate is then a property of the stamps, not of the machine's load.
  const std::string epoch = "sim.epoch=" + std::to_string(mocap::io::NowUtime());
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);  // dies with the test, whatever ends it
    for (int f = 3; f < 1024; ++f) close(f);
    const std::string r = std::to_string(rate);
    execl(MOCAP_SENSORD_BIN, MOCAP_SENSORD_BIN, "--lcm-url", url.c_str(), "--wearer", "mc", "--segment", "l_shank",
          "--rate", r.c_str(), "--prefix", "MCAST/", "--log-level", "warn", "--set", epoch.c_str(), nullptr);
    _exit(127);
  }
  // Receive for `seconds`, then SIGTERM: the daemon must exit 0 and its final health report arrive.
  const auto t_end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < t_end) lcm.handleTimeout(50);
  kill(pid, SIGTERM);
  const auto drain_end = std::chrono::steady_clock::now() + 1500ms;
  int st = 0;
  bool exited = false;
  while (std::chrono::steady_clock::now() < drain_end) {
    lcm.handleTimeout(50);
    if (!exited && waitpid(pid, &st, WNOHANG) == pid) exited = true;
  }
  if (!exited) {
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
  }
  ASSERT_TRUE(exited) << "daemon did not stop on SIGTERM";
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);

  ASSERT_GT(rx.samples.size(), 10u);
  // Nothing lost over multicast: sequence numbers contiguous, and the last health report counts
  // exactly what arrived.
  for (size_t i = 1; i < rx.samples.size(); ++i) ASSERT_EQ(rx.samples[i].seq, rx.samples[i - 1].seq + 1);
  ASSERT_FALSE(rx.health.empty());
  EXPECT_EQ(rx.health.back().samples_published, static_cast<int64_t>(rx.samples.size()));
  EXPECT_EQ(rx.health.back().samples_dropped, 0);
  // The configured rate, from the acquisition stamps (the first and last sample): exact on the
  // shared epoch whatever the load (host-clock stamps moved by a late start and its catch-up:
  // 1.138 was seen). How steady the daemon keeps the wall-clock schedule is mocap-bench-sensord's.
  const double span = 1e-6 * static_cast<double>(rx.samples.back().utime - rx.samples.front().utime);
  const double achieved = (rx.samples.size() - 1) / span;
  EXPECT_NEAR(achieved / rate, 1.0, 0.001) << achieved << " Hz";
  // Health during the run reports the samples published per wall-clock period: how steady that is
  // depends on the machine's load (mocap-bench-sensord measures it), so only that it reports.
  int reports = 0;
  for (size_t i = 1; i + 1 < rx.health.size(); ++i) {
    EXPECT_GT(rx.health[i].rate_achieved_hz, 0);
    ++reports;
  }
  EXPECT_GE(reports, static_cast<int>(seconds) - 2);
  std::printf("rate %.0f Hz: %zu samples in %.2f s (%.2f Hz achieved), health jitter %.1f us\n", rate,
              rx.samples.size(), span, achieved, rx.health[rx.health.size() / 2].jitter_us);
}

TEST(SensordMulticast, PublishesAtTheConfiguredRate100Hz) {
  if (!mocap::io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace (see tests/CMakeLists.txt)";
  RunAt(100, 4, 7701);
}

TEST(SensordMulticast, PublishesAtTheConfiguredRate1kHz) {
  if (!mocap::io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace (see tests/CMakeLists.txt)";
  RunAt(1000, 4, 7702);
}

pid_t Start(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);  // dies with the test, whatever ends it
    for (int f = 3; f < 1024; ++f) close(f);
    std::vector<char*> av;
    for (const auto& a : args) av.push_back(const_cast<char*>(a.c_str()));
    av.push_back(nullptr);
    execv(av[0], av.data());
    _exit(127);
  }
  return pid;
}

int WaitExit(pid_t pid, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int st = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    std::this_thread::sleep_for(20ms);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &st, 0);
  return -2;
}

struct PostureRx {
  std::vector<mocap::body_posture_t> p;
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const mocap::body_posture_t* m) { p.push_back(*m); }
};

TEST(FusiondMulticast, SensorsFusionAndTheCaptureCommandAsProcesses) {
  // Three sensor daemons on a still arm, the fusion process, and mocap-cmd capturing the reference
  // pose from the command line: every process over real multicast; after the capture the arm's
  // segments are in the capture's (neutral) posture and tracked; everything exits 0.
  if (!mocap::io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace";
  const std::string url = "udpm://239.255.76.67:7703?ttl=0&recv_buf_size=4194304";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  PostureRx rx;
  lcm.subscribe("FU/MOCAP/arm/POSTURE", &PostureRx::Handle, &rx);
  std::vector<pid_t> sensors;
  for (const char* seg : {"r_upper_arm", "r_forearm", "r_hand"})
    sensors.push_back(Start({MOCAP_SENSORD_BIN, "--lcm-url", url, "--wearer", "arm", "--segment", seg, "--prefix", "FU/",
                             "--set", "sim.motion=static", "--duration", "9", "--log-level", "warn"}));
  const pid_t fusion = Start({MOCAP_FUSIOND_BIN, "--lcm-url", url, "--prefix", "FU/", "--duration", "9"});
  auto spin = [&](double s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
    while (std::chrono::steady_clock::now() < end) lcm.handleTimeout(20);
  };
  spin(4);  // filters converge on the still arm
  const pid_t cmd = Start({MOCAP_CMD_BIN, "capture-reference-pose", "--wearer", "arm", "--lcm-url", url, "--prefix",
                           "FU/", "--timeout", "3"});
  spin(3);
  EXPECT_EQ(WaitExit(cmd, 5), 0);
  spin(1);
  ASSERT_GT(rx.p.size(), 300u);
  const auto& last = rx.p.back();
  for (int s : {6, 7, 8}) {
    // The capture's default posture is the neutral one: the upper arm hanging, the elbow 10 deg
    // flexed (forearm and hand pitched forward about the lateral axis).
    const mocap::Quat q{last.q_ws[s][0], last.q_ws[s][1], last.q_ws[s][2], last.q_ws[s][3]};
    const mocap::Quat expected = s == 6 ? mocap::Quat::Identity() : mocap::FromAxisAngle({0, 1, 0}, 10 * M_PI / 180);
    EXPECT_LT(mocap::AngleBetween(q, expected) * 180 / M_PI, 1.0) << s;
    EXPECT_EQ(last.segment_state[s], mocap::body_posture_t::SEGMENT_TRACKED) << s;
  }
  for (pid_t p : sensors) EXPECT_EQ(WaitExit(p, 5), 0);
  EXPECT_EQ(WaitExit(fusion, 5), 0);
}

struct FixRx {
  std::vector<mocap::root_fix_t> f;
  void Handle(const lcm::ReceiveBuffer*, const std::string&, const mocap::root_fix_t* m) { f.push_back(*m); }
};

TEST(PositiondMulticast, SimulatedRtkRootFollowsTheWalkInThePosture) {
  // mocap-positiond (simulated RTK receiver, antenna on the pelvis), one sensor daemon on the pelvis
  // and mocap-fusiond over real multicast: the posture's root follows the simulated walk.
  if (!mocap::io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace";
  const std::string url = "udpm://239.255.76.67:7705?ttl=0&recv_buf_size=4194304";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  PostureRx rx;
  FixRx fx;
  lcm.subscribe("PO/MOCAP/walker/POSTURE", &PostureRx::Handle, &rx);
  lcm.subscribe("PO/MOCAP/walker/FIX", &FixRx::Handle, &fx);
  const pid_t sensor = Start({MOCAP_SENSORD_BIN, "--lcm-url", url, "--wearer", "walker", "--segment", "pelvis", "--prefix", "PO/",
                              "--set", "sim.motion=static", "--duration", "7", "--log-level", "warn"});
  const pid_t fusion = Start({MOCAP_FUSIOND_BIN, "--lcm-url", url, "--prefix", "PO/", "--duration", "7"});
  const pid_t pos = Start({MOCAP_POSITIOND_BIN, "--lcm-url", url, "--wearer", "walker", "--prefix", "PO/", "--source", "sim",
                           "--set", "sim.profile=rtk", "--set", "sim.speed=3", "--set", "antenna.segment=pelvis",
                           "--origin", "52.0 4.37 0", "--duration", "6"});
  const auto end = std::chrono::steady_clock::now() + 7s;
  while (std::chrono::steady_clock::now() < end) lcm.handleTimeout(20);
  EXPECT_EQ(WaitExit(pos, 5), 0);
  EXPECT_EQ(WaitExit(sensor, 5), 0);
  EXPECT_EQ(WaitExit(fusion, 5), 0);
  ASSERT_GT(fx.f.size(), 30u);
  mocap::positioning::FixSimulatorConfig c = mocap::positioning::FixSimulatorConfig::Preset("rtk");
  c.speed = 3;
  mocap::positioning::FixSimulator sim(c);
  const int64_t t0 = fx.f.front().utime;  // the first fix is valid at the simulator's t = 0
  int checked = 0;
  double worst = 0, travelled = 0;
  for (const auto& p : rx.p) {
    const double t = 1e-6 * static_cast<double>(p.utime - t0);
    if (t < 1.0 || t > 5.5 || p.root_state != mocap::body_posture_t::ROOT_FIX) continue;
    const mocap::Vec3 truth = sim.Truth(t);
    worst = std::max(worst, std::hypot(p.p_w_root[0] - truth.x, p.p_w_root[1] - truth.y));
    travelled = std::max(travelled, std::hypot(p.p_w_root[0] - sim.Truth(0).x, p.p_w_root[1] - sim.Truth(0).y));
    ++checked;
  }
  EXPECT_GT(checked, 200);
  EXPECT_LT(worst, 0.15) << "root vs simulated truth, m";
  EXPECT_GT(travelled, 5.0);  // it really moved
  std::printf("root vs truth: %d postures, worst horizontal error %.3f m, %.1f m travelled\n", checked, worst, travelled);
}

}  // namespace

struct AckRx {
  std::vector<mocap::command_ack_t> a;
  std::vector<mocap::sensor_health_t> h;
  std::vector<mocap::node_status_t> n;
  void Node(const lcm::ReceiveBuffer*, const std::string&, const mocap::node_status_t* m) { n.push_back(*m); }
  void Ack(const lcm::ReceiveBuffer*, const std::string&, const mocap::command_ack_t* m) { a.push_back(*m); }
  void Health(const lcm::ReceiveBuffer*, const std::string&, const mocap::sensor_health_t* m) { h.push_back(*m); }
};

TEST(SensordMulticast, SetResetCommandGetsThroughAFloodAndMalformedCommandsAreCounted) {
  // The daemon reads the group itself (recvmmsg) and keeps only the command channel: 60000 other
  // messages in a second around it, ten malformed commands (a zero string length makes lcm-gen's
  // decoder throw), then one CMD_MAG_SET_RESET: it is answered, the ten are counted, the daemon
  // runs on and exits 0.
  if (!mocap::io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace";
  const std::string url = "udpm://239.255.76.67:7707?ttl=0&recv_buf_size=4194304";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  AckRx rx;
  lcm.subscribe("SR/MOCAP/CMD_ACK", &AckRx::Ack, &rx);
  lcm.subscribe("SR/MOCAP/sr/pelvis/HEALTH", &AckRx::Health, &rx)->setQueueCapacity(1000);
  lcm.subscribe("SR/MOCAP/NODE/sensord-sr-pelvis", &AckRx::Node, &rx)->setQueueCapacity(1000);
  const pid_t sensor = Start({MOCAP_SENSORD_BIN, "--lcm-url", url, "--wearer", "sr", "--segment", "pelvis", "--prefix", "SR/",
                              "--set", "sim.motion=static", "--set", "health_period=0.5", "--duration", "5",
                              "--log-level", "warn"});
  auto spin = [&](double s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
    while (std::chrono::steady_clock::now() < end) lcm.handleTimeout(20);
  };
  spin(1.0);
  std::vector<uint8_t> junk(120, 0x5a);
  for (int i = 0; i < 60000; ++i) {
    lcm.publish("SR/MOCAP/other" + std::to_string(i % 50) + "/pelvis/MARG", junk.data(), static_cast<unsigned>(junk.size()));
    if (i % 2000 == 0) lcm.handleTimeout(1);
  }
  mocap::command_t c;
  c.utime = 1;
  c.command_id = 77;
  c.wearer = "sr";
  c.command = mocap::command_t::CMD_MAG_SET_RESET;
  std::vector<uint8_t> bad(static_cast<size_t>(c.getEncodedSize()));
  c.encode(bad.data(), 0, static_cast<int>(bad.size()));
  // hash (8) + utime (8) + command_id (8), then the wearer's length: 0.
  for (int k = 24; k < 28; ++k) bad[static_cast<size_t>(k)] = 0;
  for (int i = 0; i < 10; ++i) lcm.publish("SR/MOCAP/CMD", bad.data(), static_cast<unsigned>(bad.size()));
  lcm.publish("SR/MOCAP/CMD", &c);
  spin(2.0);
  ASSERT_EQ(rx.a.size(), 1u);
  EXPECT_EQ(rx.a[0].command_id, 77);
  EXPECT_TRUE(rx.a[0].ok);
  EXPECT_EQ(rx.a[0].node, "sensord:sr-pelvis");
  EXPECT_EQ(WaitExit(sensor, 8), 0);
  spin(0.5);
  ASSERT_FALSE(rx.h.empty());
  // Someone else's garbage on the command channel says nothing about the sensor: its health stays
  // clean, and the process's node status counts it.
  EXPECT_EQ(rx.h.back().malformed_input, 0);
  ASSERT_FALSE(rx.n.empty());
  std::map<std::string, int64_t> counters;
  for (int i = 0; i < rx.n.back().num_counters; ++i) counters[rx.n.back().counter_names[i]] = rx.n.back().counter_values[i];
  EXPECT_EQ(counters["commands_malformed"], 10);
  EXPECT_EQ(counters["commands"], 1);
  EXPECT_GE(counters["datagrams"] + counters["kernel_drops"], 60011);
}
