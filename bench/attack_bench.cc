// mocap-bench-attack: replays the attacks of the hostile-input issue against real processes and
// prints what each cost. In a private network namespace it makes itself (root; nothing leaves the
// machine): one wearer (3 mocap-sensord, simulated boards at 100 Hz), mocap-fusiond and
// mocap-record on one multicast group, and this process as the attacker, bounded in count and
// time. Per attack: the peak RSS of fusiond, the recorder and a sensor daemon, fusiond's CPU, the
// real wearer's posture rate and receive latency during the attack, and fusiond's counters.
//   mocap-bench-attack [--seconds S (5)] [--bin DIR] [ATTACK ...]
// --bin: the mocap executables to attack (default: beside this one), e.g. an older build to
// measure "before". ATTACK: none frag phantoms wild-seq fix-mismatch commands garbage channels.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <poll.h>

#include "mocap/common/flags.h"
#include "bench_support.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/io/clock.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/udpm_receiver.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/node_status_t.hpp"
#include "mocap/ops/supervisor.h"
#include "mocap/root_fix_t.hpp"

using namespace mocap;
using bench::CpuSeconds;
using bench::Percentile;
using bench::RssMb;
using bench::Spawn;

namespace {

const char* kGroup = "239.255.76.67";




// Sends raw datagrams to the group (loopback only: we are in a private namespace), from one of
// several source ports.
class Attacker {
 public:
  Attacker(int port, int sources) : port_(port) {
    for (int i = 0; i < sources; ++i) {
      const int fd = socket(AF_INET, SOCK_DGRAM, 0);
      const unsigned char ttl = 0, loop = 1;
      setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
      setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop);
      fds_.push_back(fd);
    }
    to_.sin_family = AF_INET;
    to_.sin_port = htons(static_cast<uint16_t>(port_));
    inet_pton(AF_INET, kGroup, &to_.sin_addr);
  }
  ~Attacker() {
    for (int fd : fds_) close(fd);
  }
  void Send(const std::vector<uint8_t>& d, int source = 0) {
    sendto(fds_[static_cast<size_t>(source) % fds_.size()], d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&to_),
           sizeof to_);
    ++sent_;
  }
  // An LCM short message.
  void Message(const std::string& channel, const std::vector<uint8_t>& payload, int source = 0) {
    std::vector<uint8_t> d = {0x4c, 0x43, 0x30, 0x32};
    for (int k = 3; k >= 0; --k) d.push_back(static_cast<uint8_t>(seq_ >> (8 * k)));
    ++seq_;
    d.insert(d.end(), channel.begin(), channel.end());
    d.push_back(0);
    d.insert(d.end(), payload.begin(), payload.end());
    Send(d, source);
  }
  int64_t sent() const { return sent_; }

 private:
  int port_;
  std::vector<int> fds_;
  sockaddr_in to_{};
  uint32_t seq_ = 1;
  int64_t sent_ = 0;
};

template <typename Msg>
std::vector<uint8_t> Encode(const Msg& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

marg_sample_t Sample(const std::string& wearer, Segment s, int64_t seq, int64_t utime) {
  marg_sample_t m;
  m.utime = utime;
  m.seq = seq;
  m.sensor_id = "x";
  m.wearer = wearer;
  m.segment = static_cast<int8_t>(s);
  for (int i = 0; i < 3; ++i) m.gyro[i] = 0, m.accel[i] = i == 2 ? -9.81 : 0, m.mag[i] = i == 0 ? 20 : 40;
  m.temperature = 25;
  m.flags = 0;
  return m;
}

// Runs the attack for `seconds`, bounded in datagrams; returns the datagrams sent.
int64_t Attack(const std::string& name, Attacker& a, double seconds, const std::atomic<bool>& stop) {
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::duration<double>(seconds);
  std::mt19937 rng(7);
  int64_t i = 0;
  auto pace = [&](int per_second) {  // sleeps until datagram i is due at that rate
    std::this_thread::sleep_until(start + std::chrono::duration<double>(static_cast<double>(i) / per_second));
  };
  while (!stop && std::chrono::steady_clock::now() < end) {
    if (name == "frag") {
      // Fragment headers announcing 64 MiB and 4 MiB messages from 16 ports, each with a full
      // 60 kB fragment of data: 200 a second.
      std::vector<uint8_t> d = {0x4c, 0x43, 0x30, 0x33};
      const uint32_t seq = static_cast<uint32_t>(i), size = (i % 2 ? 64u : 4u) << 20, offset = 65536;
      for (uint32_t v : {seq, size, offset}) for (int k = 3; k >= 0; --k) d.push_back(static_cast<uint8_t>(v >> (8 * k)));
      d.insert(d.end(), {0, 1, 0x04, 0x00});  // fragment 1 of 1024
      d.resize(d.size() + 60000, 0x42);
      a.Send(d, static_cast<int>(i % 16));
      pace(200);
    } else if (name == "phantoms") {
      // Valid samples under ever new wearer names: 30000 a second.
      const std::string w = "p" + std::to_string(i % 100000);
      a.Message(channels::Marg(w, Segment::kHead), Encode(Sample(w, Segment::kHead, i / 100000, io::NowUtime())));
      if (i % 100 == 0) pace(30000);
    } else if (name == "wild-seq") {
      // Into the real wearer's pelvis: seq 9e18, then utime 9e18, then INT64_MIN, 4 a second.
      marg_sample_t m = Sample("ann", Segment::kPelvis, 1, io::NowUtime());
      if (i % 3 == 0) m.seq = 9000000000000000000;
      if (i % 3 == 1) m.utime = 9000000000000000000;
      if (i % 3 == 2) m.utime = INT64_MIN;
      a.Message(channels::Marg("ann", Segment::kPelvis), Encode(m));
      pace(4);
    } else if (name == "fix-mismatch") {
      root_fix_t f{};
      f.utime = f.receive_utime = io::NowUtime();
      f.wearer = "ann";
      f.source = "mallory";
      f.fix_type = root_fix_t::FIX_RTK_FIXED;
      for (int k = 0; k < 3; ++k) f.p_local[k] = 1000, f.sigma_local[k] = 0.01, f.v_local[k] = 0;
      f.antenna_segment = static_cast<int8_t>(Segment::kPelvis);
      a.Message(channels::Fix("mallory"), Encode(f));
      pace(100);
    } else if (name == "commands") {
      command_t c{};
      c.utime = io::NowUtime();
      c.command_id = i;
      c.wearer = "";
      c.command = command_t::CMD_SAVE_STATE;  // harmless to fusiond: only the rate limit is measured
      c.argument = "";
      a.Message(channels::Command(), Encode(c));
      if (i % 10 == 0) pace(5000);
    } else if (name == "garbage") {
      std::vector<uint8_t> d(rng() % 1400);
      for (auto& b : d) b = static_cast<uint8_t>(rng());
      if (i % 2 && d.size() >= 8) d[0] = 0x4c, d[1] = 0x43, d[2] = 0x30, d[3] = (i % 4 == 1) ? 0x32 : 0x33;
      a.Send(d, static_cast<int>(i % 16));
      if (i % 10 == 0) pace(20000);
    } else if (name == "channels") {
      // Channel names LCM never sends: unprintable bytes, 64-200 characters.
      std::string ch = i % 2 ? std::string("MOCAP/\x01\x7f\x80/MARG", 15) : std::string(64 + i % 136, 'c');
      a.Message(ch, {1, 2, 3, 4});
      pace(1000);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ++i;
  }
  return a.sent();
}

struct Row {
  std::string attack;
  int64_t sent = 0;
  double rss_fusiond = 0, rss_record = 0, rss_sensord = 0, cpu_fusiond = 0;
  double rate_hz = NAN, p50_ms = NAN, p99_ms = NAN, gap_ms = NAN;
  std::map<std::string, int64_t> node;
  int64_t log_events = -1;
  bool log_readable = false;
  bool root_forged = false;  // ann (no position source) was placed somewhere
};


Row RunOne(const std::string& attack, const std::string& bin, double seconds, int port) {
  Row row;
  row.attack = attack;
  const std::string url = "udpm://" + std::string(kGroup) + ":" + std::to_string(port) + "?ttl=0&recv_buf_size=4194304";
  const std::string dir = "/tmp/mocap_bench_attack_" + std::to_string(getpid());
  std::string out;
  ops::RunCapture({"mkdir", "-p", dir}, &out);
  const double total = seconds + 4;  // 2 s to settle, the attack, 2 s after
  const std::string dur = std::to_string(total + 1);
  std::vector<pid_t> sensors;
  for (const char* s : {"pelvis", "l_thigh", "r_thigh"})
    sensors.push_back(Spawn({bin + "/mocap-sensord", "--lcm-url", url, "--wearer", "ann", "--segment", s, "--duration", dur,
                             "--log-level", "warn", "--set", "sim.motion=static"},
                            dir + "/sensord_" + s + ".txt"));
  const pid_t fusion = Spawn({bin + "/mocap-fusiond", "--lcm-url", url, "--duration", dur}, dir + "/fusiond.txt");
  const std::string log = dir + "/attack.lcmlog";
  const pid_t record = Spawn({bin + "/mocap-record", "--lcm-url", url, "--duration", dur, "-q", log}, dir + "/record.txt");
  // The observer: ann's postures (receive latency), fusiond's node status.
  io::UdpmAddress ua;
  io::ParseUdpmUrl(url, &ua);
  io::UdpmReceiver rx(ua);
  std::vector<double> lat_ms;
  std::vector<int64_t> recv_us;
  int64_t attack_start = 0, attack_end = 0;
  const std::string ch_posture = channels::Posture("ann"), ch_node = channels::NodeStatus("fusiond");
  const io::UdpmReceiver::Handler on = [&](const std::string& ch, const uint8_t* d, int n) {
    const int64_t now = io::NowUtime();
    if (ch == ch_posture) {
      body_posture_t p;
      if (!DecodeLcm(&p, d, static_cast<size_t>(n))) return;
      if (std::isfinite(p.p_w_root[0])) row.root_forged = true;
      if (attack_start && now >= attack_start && now < attack_end) {
        lat_ms.push_back(1e-3 * static_cast<double>(now - p.utime));
        recv_us.push_back(now);
      }
    } else if (ch == ch_node) {
      node_status_t s;
      if (!DecodeLcm(&s, d, static_cast<size_t>(n))) return;
      for (int i = 0; i < s.num_counters; ++i) row.node[s.counter_names[static_cast<size_t>(i)]] = s.counter_values[static_cast<size_t>(i)];
    }
  };
  std::atomic<bool> stop{false};
  auto watch = [&](double s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{rx.fd(), POLLIN, 0};
      if (poll(&p, 1, 20) > 0) rx.Drain(on, 100000);
      row.rss_fusiond = std::max(row.rss_fusiond, RssMb(fusion));
      row.rss_record = std::max(row.rss_record, RssMb(record));
      row.rss_sensord = std::max(row.rss_sensord, RssMb(sensors[0]));
    }
  };
  watch(2.0);
  const double cpu0 = CpuSeconds(fusion);
  attack_start = io::NowUtime();
  attack_end = attack_start + static_cast<int64_t>(seconds * 1e6);
  int64_t sent = 0;
  std::thread attacker([&] {
    Attacker a(port, 16);
    sent = Attack(attack, a, seconds, stop);
  });
  watch(seconds);
  stop = true;
  attacker.join();
  row.cpu_fusiond = (CpuSeconds(fusion) - cpu0) / seconds;
  row.sent = sent;
  watch(2.0);
  for (pid_t p : sensors) kill(p, SIGTERM);
  kill(fusion, SIGTERM);
  kill(record, SIGTERM);
  for (pid_t p : sensors) waitpid(p, nullptr, 0);
  waitpid(fusion, nullptr, 0);
  waitpid(record, nullptr, 0);
  row.rate_hz = static_cast<double>(recv_us.size()) / seconds;
  row.p50_ms = Percentile(lat_ms, 0.5);
  row.p99_ms = Percentile(lat_ms, 0.99);
  double gap = 0;
  for (size_t i = 1; i < recv_us.size(); ++i) gap = std::max(gap, 1e-3 * static_cast<double>(recv_us[i] - recv_us[i - 1]));
  row.gap_ms = gap;
  try {
    io::LcmLogReader r(log);
    io::LogEvent ev;
    int64_t n = 0;
    while (r.Next(&ev)) ++n;
    row.log_events = n;
    row.log_readable = !r.damaged();
  } catch (const std::exception&) {
  }
  ops::RunCapture({"rm", "-rf", dir}, &out);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string usage =
      "usage: mocap-bench-attack [--seconds S (5)] [--bin DIR] [ATTACK ...]\n"
      "Replays the hostile-input attacks against one wearer (3 mocap-sensord), mocap-fusiond and\n"
      "mocap-record in a private network namespace (root) and prints a table. ATTACK (default all):\n"
      "  none          no attack (the reference figures)\n"
      "  frag          200 fragments/s from 16 ports announcing 64 MiB and 4 MiB messages\n"
      "  phantoms      30000 valid samples/s under 100000 wearer names\n"
      "  wild-seq      4 samples/s into the real wearer's pelvis with seq 9e18, utime 9e18 or INT64_MIN\n"
      "  fix-mismatch  100 fixes/s naming the real wearer on another wearer's channel\n"
      "  commands      5000 commands/s for every wearer\n"
      "  garbage       20000 random datagrams/s (half with LCM's magic)\n"
      "  channels      1000 messages/s on channel names LCM never sends (unprintable, too long)\n"
      "";
  double seconds = 5;
  std::string bin = ops::SelfDir();
  std::vector<std::string> attacks;
  const std::vector<std::string> all = {"none", "frag", "phantoms", "wild-seq", "fix-mismatch", "commands", "garbage", "channels"};
  FlagParser flags("mocap-bench-attack", usage);
  flags.SetUsage("mocap-bench-attack [--seconds S] [--bin DIR] [ATTACK ...]");
  flags.AddDouble("seconds", 0, &seconds, "length of each attack, 1..60 s");
  flags.AddString("bin", 0, &bin, "DIR", "the executables to attack (default: beside this one)");
  flags.AddExit(exit_code::kOk, "done");
  flags.AddExit(exit_code::kFailure, "no private network namespace (run as root)");
  flags.AddExit(exit_code::kUsage, "bad flags");
  for (const auto& a : flags.ParseOrExit(argc, argv)) {
    if (std::find(all.begin(), all.end(), a) == all.end()) {
      std::cerr << "mocap-bench-attack: unknown attack '" << a << "' (see --help)\n";
      return exit_code::kUsage;
    }
    attacks.push_back(a);
  }
  if (!(seconds >= 1 && seconds <= 60)) {
    std::cerr << "mocap-bench-attack: --seconds: a number in 1..60\n";
    return exit_code::kUsage;
  }
  if (attacks.empty()) attacks = all;
  std::string why;
  if (!ops::IsolateNetwork(&why)) {
    std::cerr << "mocap-bench-attack: cannot make a private network namespace (" << why << "); run as root\n";
    return 1;
  }
  signal(SIGPIPE, SIG_IGN);
  std::vector<Row> rows;
  int port = 7800;
  for (const auto& a : attacks) {
    std::fprintf(stderr, "attack %-12s (%.0f s + 4 s) ...\n", a.c_str(), seconds);
    rows.push_back(RunOne(a, bin, seconds, port++));
  }
  std::printf("hostile input: one wearer (3 mocap-sensord at 100 Hz), mocap-fusiond, mocap-record; %s; %.0f s attacks\n",
              bin.c_str(), seconds);
  std::printf("%-13s %8s %7s %7s %7s %6s %7s %7s %7s %7s  %s\n", "attack", "sent", "fus MB", "rec MB", "sen MB",
              "fus %", "ann Hz", "p50 ms", "p99 ms", "gap ms", "log / fusiond counters");
  for (const Row& r : rows) {
    std::ostringstream c;
    c << (r.log_readable ? "readable " : "DAMAGED ") << r.log_events << " ev";
    if (r.root_forged) c << ", ANN MOVED BY A FORGED FIX";
    for (const char* k : {"malformed", "datagrams_malformed", "fragments_dropped", "partials_evicted", "kernel_drops",
                          "wearers", "wearers_refused", "wearers_expired", "samples_lost", "samples_out_of_order",
                          "fixes_mismatched", "commands", "commands_rate_limited"}) {
      const auto it = r.node.find(k);
      if (it != r.node.end() && it->second != 0) c << ", " << k << " " << it->second;
    }
    std::printf("%-13s %8lld %7.1f %7.1f %7.1f %6.0f %7.1f %7.2f %7.2f %7.0f  %s\n", r.attack.c_str(),
                static_cast<long long>(r.sent), r.rss_fusiond, r.rss_record, r.rss_sensord, 100 * r.cpu_fusiond, r.rate_hz,
                r.p50_ms, r.p99_ms, r.gap_ms, c.str().c_str());
  }
  return 0;
}
