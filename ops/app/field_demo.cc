#include "field_demo.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "mocap/body_posture_t.hpp"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/common/stats.h"
#include "mocap/io/clock.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/line_reader.h"
#include "mocap/link/auth.h"
#include "mocap/link/topics.h"
#include "mocap/node_status_t.hpp"
#include "mocap/ops/supervisor.h"
#include "mocap/root_fix_t.hpp"
#include "mocap/sensor_health_t.hpp"
#include "mocap/wearer_health_t.hpp"

namespace mocap::demo {
namespace {

constexpr const char* kBrokerIp = "10.77.0.1";
constexpr int kBrokerPort = 8883;
constexpr const char* kBroadcast = "10.77.0.255";
constexpr int64_t kSpoofSeq = 777000777, kStolenSeq = 777000778;  // the intruder's postures, by seq
constexpr int64_t kSpoofCommandId = 777001, kStolenCommandId = 777002;
constexpr int kSpoofCopies = 20;  // each LCM spoof is sent this often (the radio loses some)

std::string Body(const std::string& w) { return "body-" + w; }

template <class Msg>
std::string Encoded(const Msg& m) {
  std::string b(static_cast<size_t>(m.getEncodedSize()), '\0');
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

// One LCM datagram (the small-message form: "LC02", a sequence number, the channel, the payload).
std::string LcmDatagram(const std::string& channel, const std::string& payload, uint32_t seq) {
  std::string d;
  const uint32_t magic = htonl(0x4c433032u), s = htonl(seq);
  d.append(reinterpret_cast<const char*>(&magic), 4).append(reinterpret_cast<const char*>(&s), 4);
  d.append(channel).push_back('\0');
  return d + payload;
}

bool Accepts(const std::string& ip, int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, ip.c_str(), &a.sin_addr);
  const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  close(fd);
  return ok;
}

// The last counters of a node status channel in a log, by name.
struct LastStatus {
  std::map<std::string, std::map<std::string, int64_t>> by_channel;
  void Take(const std::string& ch, const std::vector<uint8_t>& data) {
    node_status_t n;
    if (!DecodeLcm(&n, data.data(), data.size())) return;
    auto& c = by_channel[ch];
    for (int i = 0; i < n.num_counters && i < static_cast<int>(n.counter_values.size()); ++i) c[n.counter_names[i]] = n.counter_values[i];
  }
  int64_t Get(const std::string& ch, const std::string& name) const {
    auto it = by_channel.find(ch);
    if (it == by_channel.end()) return 0;
    auto jt = it->second.find(name);
    return jt == it->second.end() ? 0 : jt->second;
  }
};


}  // namespace

FieldDemo::FieldDemo(Options o) : o_(std::move(o)) {
  net_ = std::make_unique<ops::FieldNetwork>("mocapfield0");
  net_->AddHost("base", kBrokerIp);
  bool tuned = net_->TuneTcpForRadio("base");  // (the broker's retransmissions to the bodies)
  for (size_t i = 0; i < o_.wearers.size(); ++i) {
    net_->AddHost(Body(o_.wearers[i]), "10.77.0." + std::to_string(10 + i));
    net_->SetLoss(Body(o_.wearers[i]), o_.loss);
    tuned = net_->TuneTcpForRadio(Body(o_.wearers[i])) && tuned;
  }
  if (!tuned)
    std::fprintf(stderr, "mocap-demo: this kernel lacks net.ipv4.tcp_rto_min_us / tcp_rto_max_ms (Linux 6.11 / 6.15): TCP keeps "
                         "its own retransmission timeouts; links recover more slowly\n");
  net_->AddHost("intruder", "10.77.0.250");
  cred_ = ops::MakeFieldCredentials(o_.out + "/field", o_.site_name, o_.wearers, kBrokerIp, kBrokerPort);
  net_->Enter("base");
  StartBroker();
}

FieldDemo::~FieldDemo() {
  if (intruder_.joinable()) intruder_.join();
  StopBroker();
}

void FieldDemo::StartBroker() {
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    const int fd = open((o_.out + "/logs/mosquitto.log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) dup2(fd, 1), dup2(fd, 2);
    execlp("mosquitto", "mosquitto", "-c", cred_.broker_conf.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  broker_ = pid;
  for (int i = 0; i < 200; ++i) {  // (at most 10 s)
    if (Accepts(kBrokerIp, kBrokerPort)) return;
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) break;
    usleep(50000);
  }
  throw std::runtime_error("mosquitto did not start (see " + o_.out + "/logs/mosquitto.log)");
}

void FieldDemo::StopBroker() {
  if (broker_ <= 0) return;
  kill(broker_, SIGTERM);
  for (int i = 0; i < 100; ++i) {
    int st = 0;
    if (waitpid(broker_, &st, WNOHANG) == broker_) {
      broker_ = -1;
      return;
    }
    usleep(50000);
  }
  kill(broker_, SIGKILL);
  waitpid(broker_, nullptr, 0);
  broker_ = -1;
}

std::string FieldDemo::SiteKeys(int64_t epoch_utime) const {
  std::ostringstream o;
  o << "\n# The field: a body computer per wearer, the base, one broker (mocap-demo --field).\n"
    << "site.auth_key_file = " << cred_.site_key << "\nbridge.broker = " << kBrokerIp << ":" << kBrokerPort << "\n"
    << "bridge.cafile = " << cred_.ca_cert << "\nbridge.base.username = " << cred_.base_user << "\n"
    << "bridge.base.password_file = " << cred_.base_password_file << "\n";
  for (const auto& w : o_.wearers)
    o << "wearer." << w << ".fusion_at = body\nwearer." << w << ".bridge.username = " << cred_.body_user.at(w) << "\nwearer." << w
      << ".bridge.password_file = " << cred_.body_password_file.at(w) << "\nwearer." << w << ".sim.epoch = " << epoch_utime << "\n";
  return o.str();
}

std::vector<ops::ProcessSpec> FieldDemo::Plan(const std::string& site_file, double seconds) const {
  std::vector<ops::ProcessSpec> plan;
  auto launch = [&](const std::string& role, const std::string& wearer, double s) {
    std::vector<std::string> a = {o_.bin_dir + "/mocap-launch", "-c", site_file, "--role", role, "--bin-dir", o_.bin_dir, "-q",
                                  "--status-period", "0", "--duration", std::to_string(s)};
    if (role == "base") {
      a.insert(a.end(), {"--out-dir", o_.out, "--log-dir", o_.out + "/logs/base"});
    } else {
      const std::string dir = o_.out + "/bodies/" + wearer;
      mkdir((o_.out + "/bodies").c_str(), 0755);
      mkdir(dir.c_str(), 0755);
      unlink((dir + "/demo.lcmlog").c_str());
      a.insert(a.end(), {"-w", wearer, "--record", "--out-dir", dir, "--log-dir", o_.out + "/logs/" + wearer});
    }
    ops::ProcessSpec p;
    p.name = role == "base" ? "base" : Body(wearer);
    p.argv = role == "base" ? a : net_->In(Body(wearer), a);
    p.stop_stage = role == "base" ? 1 : 0;
    return p;
  };
  plan.push_back(launch("base", "", seconds + 3));  // the base records the bodies' last postures
  for (const auto& w : o_.wearers) plan.push_back(launch("body", w, seconds));
  return plan;
}

void FieldDemo::Tick(double since_epoch) {
  // The last wearer's radio goes silent: every packet of its link lost, as out of range (the TCP
  // connection is not told; keepalives find out), then back at the site's loss.
  if (o_.outage_s > 0 && !outage_started_ && since_epoch >= o_.outage_at_s) {
    outage_started_ = true;
    net_->SetLoss(Body(o_.wearers.back()), 1.0);
    outage_start_utime_ = io::NowUtime();
  }
  if (outage_started_ && !outage_ended_ && io::NowUtime() >= outage_start_utime_ + static_cast<int64_t>(o_.outage_s * 1e6)) {
    outage_ended_ = true;
    net_->SetLoss(Body(o_.wearers.back()), o_.loss);
    outage_end_utime_ = io::NowUtime();
  }
  if (o_.intrude_at_s > 0 && !intruded_ && since_epoch >= o_.intrude_at_s) {
    intruded_ = true;
    intruder_ = std::thread(&FieldDemo::Intrude, this);
  }
  const bool after_outage = o_.outage_s <= 0 || (outage_ended_ && io::NowUtime() >= outage_end_utime_ + 3000000);
  if (o_.restart_at_s > 0 && !restarted_ && since_epoch >= o_.restart_at_s && after_outage) {
    restarted_ = true;
    const int64_t t0 = io::MonotonicUs();
    stop_utime_ = io::NowUtime();
    StopBroker();
    usleep(static_cast<useconds_t>(o_.broker_down_s * 1e6));
    StartBroker();
    ++broker_restarts_;
    std::lock_guard<std::mutex> l(mu_);
    back_us_ = io::MonotonicUs();
    back_utime_ = io::NowUtime();
    down_s_ = (back_us_ - t0) * 1e-6;
  }
}

void FieldDemo::PostureAtBase(const std::string& wearer) {
  std::lock_guard<std::mutex> l(mu_);
  if (back_us_ > 0 && !first_after_.count(wearer) && first_after_.size() < 1000) first_after_[wearer] = io::MonotonicUs();
}

void FieldDemo::Intrude() {
  const std::string victim = o_.wearers[0];
  // 1-3: spoofed LCM messages without the key, broadcast to the LCM port on the radio network:
  // ttl=0 keeps a host's own messages at home, but every LCM socket is bound to the port on every
  // address, so a datagram to the network's broadcast address reaches every process of every host.
  body_posture_t p{};
  p.utime = p.publish_utime = io::NowUtime();
  p.wearer = victim;
  p.seq = kSpoofSeq;
  root_fix_t f{};
  f.utime = f.receive_utime = io::NowUtime();
  f.wearer = victim;
  f.source = "sim";
  f.fix_type = root_fix_t::FIX_DGPS;
  f.p_local[1] = 1000;  // a kilometre east
  f.antenna_segment = body_posture_t::SEG_HEAD;
  command_t c{};
  c.utime = io::NowUtime();
  c.command_id = kSpoofCommandId;
  c.wearer = victim;
  c.command = command_t::CMD_RESET_FILTERS;
  // The command with a forged trailer (the format and the site's MAC are public; the key is not).
  const link::Mac mac = link::ParseSiteKey(io::ReadSecretFile(cred_.site_key)).mac;
  std::string forged = Encoded(c) + std::string(link::TrailerMagic(mac), 4) + std::string(16, '\x01');
  for (size_t i = 0; i < link::MacSize(mac); ++i) forged.push_back(static_cast<char>(0x5a ^ i));
  const std::vector<std::pair<std::string, std::string>> spoofs = {
      {"lcm_spoofed_posture", LcmDatagram(channels::Posture(victim), Encoded(p), 1)},
      {"lcm_spoofed_fix", LcmDatagram(channels::Fix(victim), Encoded(f), 2)},
      {"lcm_spoofed_command", LcmDatagram(channels::Command(), forged, 3)}};
  const std::string ns = net_->host("intruder").netns;
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid == 0) {  // (system calls only: the parent has threads)
    const int nfd = open(ns.c_str(), O_RDONLY);
    if (nfd < 0 || setns(nfd, CLONE_NEWNET) != 0) _exit(1);
    const int s = socket(AF_INET, SOCK_DGRAM, 0);
    const int one = 1;
    setsockopt(s, SOL_SOCKET, SO_BROADCAST, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(7667);
    inet_pton(AF_INET, kBroadcast, &a.sin_addr);
    for (const auto& sp : spoofs)
      for (int k = 0; k < kSpoofCopies; ++k) {
        sendto(s, sp.second.data(), sp.second.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
        usleep(2000);
      }
    _exit(0);
  }
  if (pid > 0) waitpid(pid, nullptr, 0);
  {
    std::lock_guard<std::mutex> l(mu_);
    for (const auto& sp : spoofs) attempts_.push_back({sp.first, "LCM datagrams to " + std::string(kBroadcast) + ":7667, no valid MAC", 0, ""});
  }
  // 4-8: the broker.
  const std::string dir = o_.out + "/field/intruder";
  mkdir(dir.c_str(), 0700);
  body_posture_t stolen{};
  stolen.utime = stolen.publish_utime = io::NowUtime();
  stolen.wearer = victim;
  stolen.seq = kStolenSeq;
  std::ofstream(dir + "/posture.bin", std::ios::binary) << Encoded(stolen);
  command_t sc{};
  sc.utime = io::NowUtime();
  sc.command_id = kStolenCommandId;
  sc.wearer = victim;
  sc.command = command_t::CMD_RESET_FILTERS;
  std::ofstream(dir + "/command.bin", std::ios::binary) << Encoded(sc);
  const std::string up = link::UpTopic(o_.site_name, victim, channels::Posture(victim));
  const std::string down = link::DownTopic(o_.site_name, victim, channels::Command());
  const std::vector<std::string> base = {"mosquitto_pub", "-h", kBrokerIp, "-p", std::to_string(kBrokerPort), "-q", "1", "-i", "intruder"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  std::vector<std::pair<Attempt, std::vector<std::string>>> mq = {
      {{"mqtt_without_tls", "publish a posture without TLS", 0, ""}, with({"-t", up, "-f", dir + "/posture.bin"})},
      {{"mqtt_no_credentials", "publish a posture over TLS without a credential", 0, ""},
       with({"--cafile", cred_.ca_cert, "-t", up, "-f", dir + "/posture.bin"})},
      {{"mqtt_wrong_password", "publish as " + cred_.body_user.at(victim) + " with a guessed password", 0, ""},
       with({"--cafile", cred_.ca_cert, "-u", cred_.body_user.at(victim), "-P", "guess", "-t", up, "-f", dir + "/posture.bin"})}};
  if (o_.wearers.size() > 1) {
    const std::string other = o_.wearers[1], user = cred_.body_user.at(other), pw = cred_.password.at(cred_.body_user.at(other));
    mq.push_back({{"mqtt_other_wearers_topic", "publish " + victim + "'s posture with " + user + "'s credential", 0, ""},
                  with({"--cafile", cred_.ca_cert, "-u", user, "-P", pw, "-t", up, "-f", dir + "/posture.bin"})});
    mq.push_back({{"mqtt_command_with_body_credential", "command " + victim + " with " + user + "'s credential", 0, ""},
                  with({"--cafile", cred_.ca_cert, "-u", user, "-P", pw, "-t", down, "-f", dir + "/command.bin"})});
  }
  for (auto& [a, argv] : mq) {
    a.rc = ops::RunCapture(net_->In("intruder", argv), &a.output, 15);
    a.output = a.output.substr(0, a.output.find('\n'));  // its first line says why
    std::lock_guard<std::mutex> l(mu_);
    attempts_.push_back(a);
  }
}

void FieldDemo::Analyze(const std::string& base_log, int64_t* samples_published,
                        std::map<std::string, std::pair<int64_t, int64_t>>* fusion_rx) {
  if (intruder_.joinable()) intruder_.join();
  const link::SiteKey key = link::ParseSiteKey(io::ReadSecretFile(cred_.site_key));
  struct Link {
    int64_t published = 0, delivered = 0, unsigned_at_body = 0;
    int64_t published_outage = 0, delivered_outage = 0;  // published while the broker was away or coming back
    int64_t published_in_link_outage = 0;
    std::vector<double> body_ms, base_ms;  // publish -> recorded on the body (direct LCM) / at the base
    int64_t superseded = 0, dropped = 0, refused_auth = 0, fusion_missing = 0, fusion_bad_mac = 0;
    bool spoof_command_acked = false, stolen_command_seen = false;
  };
  std::map<std::string, Link> links;
  *samples_published = 0;
  double recovery = NAN, recovery_first = NAN;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (back_us_ > 0 && first_after_.size() == o_.wearers.size()) {
      recovery = 0, recovery_first = 1e9;
      for (const auto& [w, t] : first_after_) {
        recovery = std::max(recovery, (t - back_us_) * 1e-6);
        recovery_first = std::min(recovery_first, (t - back_us_) * 1e-6);
      }
    }
  }
  // The outage: from the broker's stop to every wearer's postures flowing again.
  const int64_t outage_end = back_utime_ + static_cast<int64_t>((std::isfinite(recovery) ? recovery : 0) * 1e6);
  // ... and the last wearer's link outage, from its start to 3 s after its end.
  auto in_outage = [&](int64_t t, const std::string& w) {
    return (stop_utime_ > 0 && t >= stop_utime_ && t <= outage_end) ||
           (outage_start_utime_ > 0 && w == o_.wearers.back() && t >= outage_start_utime_ && t <= outage_end_utime_ + 3000000);
  };
  auto posture_wearer = [](const std::string& ch) -> std::string {
    if (ch.size() < 14 || ch.compare(0, 6, "MOCAP/") != 0 || ch.compare(ch.size() - 8, 8, "/POSTURE") != 0) return "";
    return ch.substr(6, ch.size() - 14);
  };
  for (const auto& w : o_.wearers) {
    Link& L = links[w];
    const std::string path = o_.out + "/bodies/" + w + "/demo.lcmlog";
    std::map<std::string, int64_t> published;
    LastStatus st;
    try {
      io::LcmLogReader log(path);
      link::Verifier v(key);
      io::LogEvent ev;
      while (log.Next(&ev)) {
        const std::string& ch = ev.channel;
        size_t n = 0;
        const bool valid = v.Verify(ch, ev.data.data(), ev.data.size(), &n) == link::Verdict::kValid;
        if (posture_wearer(ch) == w) {
          body_posture_t p;
          if (!valid) {
            ++L.unsigned_at_body;
            continue;
          }
          if (!DecodeLcm(&p, ev.data.data(), n)) continue;
          ++L.published;
          L.published_outage += in_outage(p.publish_utime, w);
          L.published_in_link_outage += outage_start_utime_ > 0 && p.publish_utime >= outage_start_utime_ && p.publish_utime < outage_end_utime_;
          L.body_ms.push_back((ev.timestamp - p.publish_utime) * 1e-3);
        } else if (ch.size() > 7 && ch.compare(ch.size() - 7, 7, "/HEALTH") == 0 && valid) {
          sensor_health_t h;
          wearer_health_t wh;
          channels::SegmentChannel sc;
          if (channels::ParseSegmentChannel(ch, &sc, "")) {
            if (DecodeLcm(&h, ev.data.data(), n)) published[ch] = h.samples_published;
          } else if (DecodeLcm(&wh, ev.data.data(), n)) {
            (*fusion_rx)[wh.wearer] = {wh.samples_received, wh.samples_lost};
          }
        } else if (ch.compare(0, 11, "MOCAP/NODE/") == 0 && valid) {
          st.Take(ch, ev.data);
        } else if (ch == channels::CommandAck()) {
          command_ack_t a;
          if (DecodeLcm(&a, ev.data.data(), ev.data.size()) && a.command_id == kSpoofCommandId) L.spoof_command_acked = true;
        } else if (ch == channels::Command()) {
          command_t c;
          if (DecodeLcm(&c, ev.data.data(), ev.data.size()) && c.command_id == kStolenCommandId) L.stolen_command_seen = true;
        }
      }
      if (log.damaged()) std::fprintf(stderr, "mocap-demo: %s: %s\n", path.c_str(), log.damage().c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mocap-demo: %s\n", e.what());
    }
    for (const auto& [ch, n] : published) *samples_published += n;
    const std::string bridge = channels::NodeStatus("bridge-body-" + w), fusion = channels::NodeStatus("fusiond-" + w);
    L.superseded = st.Get(bridge, "superseded");
    L.dropped = st.Get(bridge, "dropped_full") + st.Get(bridge, "dropped_disconnected");
    L.refused_auth = st.Get(bridge, "refused_auth_up") + st.Get(bridge, "refused_auth_down");
    L.fusion_missing = st.Get(fusion, "auth_missing");
    L.fusion_bad_mac = st.Get(fusion, "auth_bad_mac");
  }
  // The base: what arrived, with a valid MAC (the rest refused, as the renderer refuses it).
  int64_t base_refused = 0;
  bool stolen_posture_at_base = false, spoof_posture_accepted = false;
  // The outage: the base reported the wearer stale (its bridge's link_age_ms beyond --stale, 2 s),
  // and the wearer's postures came back after the link did.
  const std::string out_w = o_.wearers.back();
  bool stale_reported = false;
  int64_t max_link_age_ms = 0, resumed_utime = 0;
  LastStatus base_st;
  try {
    io::LcmLogReader log(base_log);
    link::Verifier v(key);
    io::LogEvent ev;
    while (log.Next(&ev)) {
      const std::string w = posture_wearer(ev.channel);
      if (w.empty()) {
        if (ev.channel == channels::NodeStatus("bridge-base")) {
          base_st.Take(ev.channel, ev.data);
          if (outage_start_utime_ > 0 && ev.timestamp > outage_start_utime_ && ev.timestamp < outage_end_utime_ + 1000000) {
            const int64_t age = base_st.Get(ev.channel, "link_age_ms/" + out_w);
            max_link_age_ms = std::max(max_link_age_ms, age);
            if (age > 2000 && base_st.Get(ev.channel, "wearers_stale") > 0) stale_reported = true;
          }
        }
        continue;
      }
      size_t n = 0;
      body_posture_t p;
      if (!DecodeLcm(&p, ev.data.data(), ev.data.size())) continue;
      if (p.seq == kStolenSeq) stolen_posture_at_base = true;
      if (v.Verify(ev.channel, ev.data.data(), ev.data.size(), &n) != link::Verdict::kValid) {
        ++base_refused;
        continue;
      }
      if (p.seq == kSpoofSeq) spoof_posture_accepted = true;
      if (w == out_w && outage_end_utime_ > 0 && !resumed_utime && ev.timestamp > outage_end_utime_) resumed_utime = ev.timestamp;
      if (!links.count(w)) continue;
      ++links[w].delivered;
      links[w].delivered_outage += in_outage(p.publish_utime, w);
      links[w].base_ms.push_back((ev.timestamp - p.publish_utime) * 1e-3);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mocap-demo: %s\n", e.what());
  }
  int64_t published = 0, delivered = 0, superseded = 0, dropped = 0, published_outage = 0, delivered_outage = 0;
  std::vector<double> body_ms, base_ms;
  for (const auto& [w, L] : links) {
    published += L.published, delivered += L.delivered, superseded += L.superseded, dropped += L.dropped;
    published_outage += L.published_outage, delivered_outage += L.delivered_outage;
    body_ms.insert(body_ms.end(), L.body_ms.begin(), L.body_ms.end());
    base_ms.insert(base_ms.end(), L.base_ms.begin(), L.base_ms.end());
  }
  const Link& V = links[o_.wearers[0]];
  int64_t bridges_refused = 0;
  for (const auto& [w, L] : links) bridges_refused += L.refused_auth;
  // The JSON is written later (WriteJson), inside the demo's summary: a closure over the figures.
  std::ostringstream rep;
  int refused_n = 0;
  struct Judged {
    std::string attempt, how, evidence;
    bool refused;
  };
  std::vector<Judged> judged;
  for (const Attempt& a : attempts_) {
    bool refused = false;
    std::string evidence;
    if (a.attempt == "lcm_spoofed_posture") {
      refused = !spoof_posture_accepted && bridges_refused > 0 && base_refused > 0;
      evidence = "body bridges refused " + std::to_string(bridges_refused) + " unsigned messages (not sent up); the base refused " +
                 std::to_string(base_refused) + " unsigned postures";
    } else if (a.attempt == "lcm_spoofed_fix") {
      refused = V.fusion_missing > 0;
      evidence = o_.wearers[0] + "'s fusiond refused " + std::to_string(V.fusion_missing) + " messages without a MAC";
    } else if (a.attempt == "lcm_spoofed_command") {
      refused = V.fusion_bad_mac > 0 && !V.spoof_command_acked;
      evidence = o_.wearers[0] + "'s fusiond refused " + std::to_string(V.fusion_bad_mac) + " with a bad MAC; " +
                 (V.spoof_command_acked ? "the command was ACKED" : "never acknowledged");
    } else if (a.attempt == "mqtt_other_wearers_topic") {
      refused = a.rc == 0 && !stolen_posture_at_base;  // the broker took the publish (QoS 1) and the ACL dropped it
      evidence = stolen_posture_at_base ? "the posture reached the base" : "the broker's ACL dropped it: not at the base";
    } else if (a.attempt == "mqtt_command_with_body_credential") {
      refused = a.rc == 0 && !V.stolen_command_seen;
      evidence = V.stolen_command_seen ? "the command reached the body computer" : "the ACL dropped it: never on the body's group";
    } else {
      refused = a.rc != 0;
      evidence = "mosquitto_pub exit " + std::to_string(a.rc) + ": " + a.output.substr(0, 120);
    }
    refused_n += refused;
    judged.push_back({a.attempt, a.how, evidence, refused});
    rep << "   " << (refused ? "refused " : "TAKEN   ") << a.attempt << ": " << evidence << "\n";
  }
  intrusions_refused_ = refused_n;
  intrusions_ = static_cast<int>(attempts_.size());
  const double b50 = Percentile(base_ms, 0.5), b99 = Percentile(base_ms, 0.99), d50 = Percentile(body_ms, 0.5), d99 = Percentile(body_ms, 0.99);
  const int64_t base_topic = base_st.Get(channels::NodeStatus("bridge-base"), "refused_topic");
  const int64_t base_channel = base_st.Get(channels::NodeStatus("bridge-base"), "refused_channel");
  const int restarts = broker_restarts_;
  const double down = down_s_, loss = o_.loss;
  const std::vector<std::string> wearers = o_.wearers;
  const double outage_s = o_.outage_s;
  const int64_t body_during = links[out_w].published_in_link_outage;
  const double resumed_s = resumed_utime && outage_end_utime_ ? (resumed_utime - outage_end_utime_) * 1e-6 : NAN;
  outage_line_ = outage_s > 0
                     ? "   " + out_w + "'s link silent " + std::to_string(static_cast<int>(outage_s)) + " s: the base reported it stale: " +
                           (stale_reported ? "yes" : "NO") + " (link age up to " + std::to_string(max_link_age_ms) + " ms); its body went on (" +
                           std::to_string(body_during) + " postures published meanwhile); postures at the base again " +
                           std::to_string(resumed_s).substr(0, 5) + " s after the link's return\n"
                     : "";
  write_ = [=](Json* j) {
    j->Key("field").BeginObject();
    j->Key("link_loss").Number(loss, 3).Key("body_computers").Integer(static_cast<int64_t>(wearers.size()));
    j->Key("postures_published").Integer(published).Key("postures_delivered").Integer(delivered);
    j->Key("delivery_ratio").Number(published ? static_cast<double>(delivered) / published : NAN, 5);
    // Outside the broker's restart and the link outage: what the lossy links alone deliver.
    const int64_t po = published - published_outage, dlv = delivered - delivered_outage;
    j->Key("delivery_ratio_outside_outages").Number(po ? static_cast<double>(dlv) / po : NAN, 5);
    j->Key("postures_published_during_outages").Integer(published_outage).Key("postures_delivered_during_outages").Integer(delivered_outage);
    j->Key("postures_superseded").Integer(superseded).Key("postures_dropped").Integer(dropped);
    j->Key("latency_to_base_p50_ms").Number(b50, 3).Key("latency_to_base_p99_ms").Number(b99, 3);
    j->Key("latency_on_body_p50_ms").Number(d50, 3).Key("latency_on_body_p99_ms").Number(d99, 3);
    j->Key("latency_ratio_p50").Number(b50 / d50, 3).Key("latency_ratio_p99").Number(b99 / d99, 3);
    j->Key("broker_restarts").Integer(restarts).Key("broker_down_s").Number(down, 3);
    j->Key("recovery_s").Number(recovery, 3).Key("recovery_first_s").Number(recovery_first, 3);
    j->Key("refused_at_base").Integer(base_refused).Key("refused_by_body_bridges").Integer(bridges_refused);
    j->Key("base_bridge_refused_topic").Integer(base_topic).Key("base_bridge_refused_channel").Integer(base_channel);
    if (outage_s > 0) {
      j->Key("link_outage").BeginObject().Key("wearer").String(out_w).Key("seconds").Number(outage_s, 3);
      j->Key("stale_reported").Bool(stale_reported).Key("max_link_age_ms").Integer(max_link_age_ms);
      j->Key("postures_published_meanwhile").Integer(body_during).Key("resumed_s").Number(resumed_s, 3).EndObject();
    }
    j->Key("intrusions").BeginArray();
    for (const Judged& x : judged)
      j->BeginObject().Key("attempt").String(x.attempt).Key("how").String(x.how).Key("refused").Bool(x.refused).Key("evidence").String(x.evidence).EndObject();
    j->EndArray();
    j->Key("per_link").BeginArray();
    for (const auto& w : wearers) {
      const Link& L = links.at(w);
      j->BeginObject().Key("wearer").String(w).Key("postures_published").Integer(L.published).Key("postures_delivered").Integer(L.delivered);
      j->Key("delivery_ratio").Number(L.published ? static_cast<double>(L.delivered) / L.published : NAN, 5);
      j->Key("latency_to_base_p50_ms").Number(Percentile(L.base_ms, 0.5), 3).Key("latency_to_base_p99_ms").Number(Percentile(L.base_ms, 0.99), 3);
      j->Key("superseded").Integer(L.superseded).Key("dropped").Integer(L.dropped).EndObject();
    }
    j->EndArray().EndObject();
  };
  char b[512];
  std::snprintf(b, sizeof b,
                "   field: %zu body computers, %.0f%% loss each way: postures published %lld, delivered %lld (%.4f; %lld superseded, "
                "%lld dropped); outside the outages %.4f\n   latency to the base p50 %.2f ms / p99 %.2f ms (%.1fx / %.1fx direct LCM on the body)\n"
                "   broker restarts %d (down %.2f s): postures from every wearer again %.2f s after its return\n"
                "   intrusions: %d of %zu refused\n",
                o_.wearers.size(), 100 * o_.loss, (long long)published, (long long)delivered,
                published ? static_cast<double>(delivered) / published : NAN, (long long)superseded, (long long)dropped,
                published > published_outage ? static_cast<double>(delivered - delivered_outage) / (published - published_outage) : NAN, b50, b99,
                b50 / d50, b99 / d99, broker_restarts_, down_s_, recovery, refused_n, attempts_.size());
  report_ = b + outage_line_ + rep.str();
}

}  // namespace mocap::demo
