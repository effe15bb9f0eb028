// mocap-bridge: a local LCM group <-> an MQTT broker (libmosquitto), for a wearer's body computer
// (--role body: its channels up, its commands down) or the base station (--role base: every
// wearer's channels onto the base's group, the base's commands down). See link/README.md.
#include <mosquitto.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <cstdio>
#include <deque>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/flags.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/common/number.h"
#include "mocap/io/clock.h"
#include "mocap/io/line_reader.h"
#include "mocap/io/udpm_receiver.h"
#include "mocap/link/auth.h"
#include "mocap/link/topics.h"
#include "mocap/node_status_t.hpp"

using namespace mocap;
using namespace mocap::link;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
using Clock = std::chrono::steady_clock;

struct Message {
  std::string topic;
  std::string payload;
  int qos = 0;
};

struct Counters {
  int64_t lcm_in = 0, ignored = 0, sent = 0, superseded = 0, dropped_full = 0, dropped_disconnected = 0;
  int64_t mqtt_in = 0, lcm_out = 0, refused_topic = 0, refused_channel = 0, connects = 0, disconnects = 0;
  int64_t connect_failures = 0, publish_errors = 0;
  int64_t refused_auth_up = 0, refused_auth_down = 0;  // --key: no valid MAC (missing, bad, replayed), not forwarded
};

class Bridge {
 public:
  struct Options {
    std::string role = "body", site = "site", wearer, prefix, client_id;
    std::string host = "127.0.0.1";
    int port = 1883;
    std::string cafile, certfile, keyfile, username, password_file;
    std::set<ChannelClass> up = {ChannelClass::kState, ChannelClass::kControl};
    size_t stream_queue = 20000, control_queue = 1000, max_channels = 4096, state_depth = 2;
    int keepalive = 5;
    int connect_timeout_s = 10, rto_min_ms = 20, rto_max_ms = 1000;
    std::string key_file;  // the site key: forward only what carries its valid MAC
  };

  Bridge(const Options& o, lcm::LCM* lcm) : o_(o), lcm_(lcm) {
    if (!o.key_file.empty()) {
      const SiteKey key = ParseSiteKey(io::ReadSecretFile(o.key_file));
      // One window per direction: what comes from the local group and what comes from the broker.
      verify_lcm_ = std::make_unique<Verifier>(key);
      verify_mqtt_ = std::make_unique<Verifier>(key);
      auth_ = MessageAuth(key, "bridge/" + o.role + "/" + o.wearer, static_cast<uint64_t>(io::NowUtime()));
    }
    mosquitto_lib_init();
    m_ = mosquitto_new(o.client_id.empty() ? nullptr : o.client_id.c_str(), true, this);
    if (!m_) throw std::runtime_error("mosquitto_new failed");
    // Small messages at once: no Nagle delay behind the last unacknowledged one.
    mosquitto_int_option(m_, MOSQ_OPT_TCP_NODELAY, 1);
    mosquitto_connect_callback_set(m_, &Bridge::OnConnect);
    mosquitto_disconnect_callback_set(m_, &Bridge::OnDisconnect);
    mosquitto_message_callback_set(m_, &Bridge::OnMessage);
    if (!o.username.empty()) {
      std::string pw;
      if (!o.password_file.empty()) {
        pw = io::ReadSecretFile(o.password_file);
        while (!pw.empty() && (pw.back() == '\n' || pw.back() == '\r')) pw.pop_back();
      }
      mosquitto_username_pw_set(m_, o.username.c_str(), pw.empty() ? nullptr : pw.c_str());
    }
    if (!o.cafile.empty()) {
      const int r = mosquitto_tls_set(m_, o.cafile.c_str(), nullptr, o.certfile.empty() ? nullptr : o.certfile.c_str(),
                                      o.keyfile.empty() ? nullptr : o.keyfile.c_str(), nullptr);
      if (r != MOSQ_ERR_SUCCESS) throw std::runtime_error(std::string("TLS: ") + mosquitto_strerror(r));
    }
  }
  ~Bridge() {
    mosquitto_destroy(m_);
    mosquitto_lib_cleanup();
  }

  // An LCM message of the local group.
  void FromLcm(const std::string& channel, const uint8_t* data, size_t size) {
    const auto cls = ClassOf(channel, o_.prefix);
    if (!cls) return;
    ++c_.lcm_in;
    if (o_.role == "body") {
      if (channel == o_.prefix + "MOCAP/CMD" || !o_.up.count(*cls)) {  // what came down, or a class kept local
        ++c_.ignored;
        return;
      }
      if (!Authentic(verify_lcm_.get(), channel, data, size, &c_.refused_auth_up)) return;
      Enqueue(*cls, channel, UpTopic(o_.site, o_.wearer, channel), data, size);
      return;
    }
    // base: the commands go down, to the wearer they name (or every body computer).
    if (channel != o_.prefix + "MOCAP/CMD") {
      ++c_.ignored;
      return;
    }
    if (!Authentic(verify_lcm_.get(), channel, data, size, &c_.refused_auth_down)) return;
    command_t cmd;
    const std::string w = DecodeLcm(&cmd, data, size) && !cmd.wearer.empty() && channels::IsValidWearerName(cmd.wearer)
                              ? cmd.wearer
                              : std::string(kAllWearers);
    Enqueue(ChannelClass::kControl, channel, DownTopic(o_.site, w, channel), data, size);
  }

  // One pass: connect when due, move what is queued while the socket takes it, read.
  void Step(int wait_ms) {
    const auto now = Clock::now();
    if (probe_fd_ >= 0) PollProbe(now);
    else if (!connected_ && !connecting_ && now >= next_connect_) Connect(now);
    // A handshake (TCP, TLS, CONNACK) over a lossy radio may take a while: let it, up to a bound.
    if (connecting_ && now >= connect_deadline_) {
      Lost("connect " + o_.host + ":" + std::to_string(o_.port) + ": no CONNACK within " + std::to_string(o_.connect_timeout_s) + " s");
    }
    if (connected_) Flush();
    if (!connected_ && !connecting_) {
      if (probe_fd_ >= 0) {
        pollfd p{probe_fd_, POLLOUT, 0};
        poll(&p, 1, wait_ms);  // the probe's answer, or the next pass
      } else {
        poll(nullptr, 0, wait_ms);  // no connection: wait, do not spin
      }
      return;
    }
    {
      const int r = mosquitto_loop(m_, std::max(0, wait_ms), 1);
      if (r != MOSQ_ERR_SUCCESS && r != MOSQ_ERR_NO_CONN && (connected_ || connecting_)) Lost(std::string("loop: ") + mosquitto_strerror(r));
      if (connected_) Flush();
    }
  }

  const Counters& counters() const { return c_; }
  /// This bridge's own messages (its node status): signed with --key.
  MessageAuth& auth() { return auth_; }
  /// --key: the verdicts of both directions together.
  Verifier::Counts auth_counts() const {
    Verifier::Counts s;
    for (const Verifier* v : {verify_lcm_.get(), verify_mqtt_.get()})
      if (v) {
        s.valid += v->counts().valid, s.missing += v->counts().missing, s.bad_mac += v->counts().bad_mac;
        s.replayed += v->counts().replayed, s.too_many_senders += v->counts().too_many_senders;
      }
    return s;
  }
  bool connected() const { return connected_; }
  size_t queued() const {
    size_t n = stream_.size() + control_.size();
    for (const auto& [ch, q] : state_) n += q.size();
    return n;
  }
  std::string last_error() const { return last_error_; }

 private:
  void Enqueue(ChannelClass cls, const std::string& channel, std::string topic, const uint8_t* data, size_t size) {
    Message m{std::move(topic), std::string(reinterpret_cast<const char*>(data), size), cls == ChannelClass::kControl ? 1 : 0};
    switch (cls) {
      case ChannelClass::kState: {
        // Latest wins, over the newest o_.state_depth of a channel: two postures that arrive
        // together because this process was not run in between (a loaded machine) both go; under
        // backpressure the older ones are superseded, never sent.
        auto it = state_.find(channel);
        if (it != state_.end()) {
          auto& q = it->second;
          if (q.size() >= o_.state_depth) {
            ++c_.superseded;
            q.pop_front();  // (its place in state_order_ passes to the one behind it)
          } else {
            state_order_.push_back(channel);
          }
          q.push_back(std::move(m));
        } else if (state_.size() >= o_.max_channels) {
          ++c_.dropped_full;
        } else {
          state_[channel].push_back(std::move(m));
          state_order_.push_back(channel);
        }
        break;
      }
      case ChannelClass::kStream:
      case ChannelClass::kControl: {
        auto& q = cls == ChannelClass::kStream ? stream_ : control_;
        const size_t cap = cls == ChannelClass::kStream ? o_.stream_queue : o_.control_queue;
        if (q.size() >= cap) {
          q.pop_front();
          ++(connected_ ? c_.dropped_full : c_.dropped_disconnected);
        }
        q.push_back(std::move(m));
        break;
      }
    }
  }

  bool Publish(const Message& m) {
    const int r = mosquitto_publish(m_, nullptr, m.topic.c_str(), static_cast<int>(m.payload.size()), m.payload.data(), m.qos, false);
    if (r == MOSQ_ERR_SUCCESS) {
      ++c_.sent;
      return true;
    }
    ++c_.publish_errors;
    if (r == MOSQ_ERR_NO_CONN || r == MOSQ_ERR_CONN_LOST) Lost(std::string("publish: ") + mosquitto_strerror(r));
    return false;
  }

  // While the socket drains (libmosquitto holds nothing unwritten), hand it the next message:
  // control first, then the stream in order, then each state channel's newest.
  void Flush() {
    for (int guard = 0; guard < 100000 && connected_; ++guard) {
      if (mosquitto_want_write(m_)) {
        if (mosquitto_loop_write(m_, 1) != MOSQ_ERR_SUCCESS) return;
        if (mosquitto_want_write(m_)) return;  // the kernel's buffer is full: wait (state keeps its newest)
      }
      if (!control_.empty()) {
        if (!Publish(control_.front())) return;
        control_.pop_front();
      } else if (!stream_.empty()) {
        if (!Publish(stream_.front())) return;
        stream_.pop_front();
      } else if (!state_order_.empty()) {
        const std::string ch = state_order_.front();
        state_order_.pop_front();
        auto it = state_.find(ch);
        if (it == state_.end() || it->second.empty()) continue;
        const Message m = std::move(it->second.front());
        it->second.pop_front();
        if (it->second.empty()) state_.erase(it);
        if (!Publish(m)) return;
      } else {
        return;
      }
    }
  }

  // libmosquitto's connect blocks until TCP (and TLS) are up. So first a probe, a non-blocking
  // TCP connect polled from Step: a link that is gone costs this loop nothing; the SYN gets 3 s
  // (the kernel sends it at 0, 1 and 2 s: over a radio losing 30% each way, 87% get through).
  void Connect(Clock::time_point now) {
    addrinfo hints{}, *res = nullptr;
    hints.ai_socktype = SOCK_STREAM;
    if (getaddrinfo(o_.host.c_str(), std::to_string(o_.port).c_str(), &hints, &res) != 0 || !res) {
      ConnectFailed(now, "cannot resolve " + o_.host);
      return;
    }
    probe_fd_ = socket(res->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    const int r = probe_fd_ < 0 ? -1 : connect(probe_fd_, res->ai_addr, res->ai_addrlen);
    const int err = errno;
    freeaddrinfo(res);
    if (probe_fd_ < 0 || (r != 0 && err != EINPROGRESS)) {
      ConnectFailed(now, std::strerror(err));
      return;
    }
    probe_deadline_ = now + std::chrono::seconds(3);
  }

  // The probe's answer (called from Step while it is out).
  void PollProbe(Clock::time_point now) {
    pollfd p{probe_fd_, POLLOUT, 0};
    if (poll(&p, 1, 0) != 1) {
      if (now >= probe_deadline_) ConnectFailed(now, "no answer within 3 s");
      return;
    }
    int err = 0;
    socklen_t len = sizeof err;
    getsockopt(probe_fd_, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) {
      ConnectFailed(now, std::strerror(err));
      return;
    }
    close(probe_fd_);
    probe_fd_ = -1;
    const int r = mosquitto_connect(m_, o_.host.c_str(), o_.port, o_.keepalive);  // the link is there: quick
    if (r != MOSQ_ERR_SUCCESS) {
      ConnectFailed(now, mosquitto_strerror(r));
      return;
    }
    connecting_ = true;  // the CONNACK arrives through the loop
    connect_deadline_ = now + std::chrono::seconds(o_.connect_timeout_s);
    TuneSocket();
  }

  void ConnectFailed(Clock::time_point now, const std::string& why) {
    if (probe_fd_ >= 0) close(probe_fd_);
    probe_fd_ = -1;
    ++c_.connect_failures;
    last_error_ = "connect " + o_.host + ":" + std::to_string(o_.port) + ": " + why;
    Backoff(now);
  }
  int probe_fd_ = -1;
  Clock::time_point probe_deadline_{};

  void Backoff(Clock::time_point now) {
    next_connect_ = now + std::chrono::milliseconds(backoff_ms_);
    backoff_ms_ = std::min(backoff_ms_ * 2, 1000);  // 0.1, 0.2, 0.4, 0.8, 1 s: an attempt a second while it is away
  }

  void Lost(const std::string& why) {
    if (connected_) {
      ++c_.disconnects;
      lost_at_ = Clock::now();
      std::fprintf(stderr, "mocap-bridge: link lost: %s\n", why.c_str());
    } else if (connecting_) {
      ++c_.connect_failures;  // an attempt that did not get through
    }
    if (connected_ || connecting_) last_error_ = why;
    connected_ = connecting_ = false;
    mosquitto_disconnect(m_);
    Backoff(Clock::now());
  }

  // A lossy radio link (link/README.md, "Lossy links"): retransmit a thin stream after a linear, not
  // a doubling, timeout; a retransmission timeout from o_.rto_min_ms (not Linux's 200 ms, made for
  // the internet's round trips) and never beyond o_.rto_max_ms (so a link that comes back is found
  // within that, not after minutes of backoff). Kernels without the options (before 6.15) keep
  // their defaults: said once.
  void TuneSocket() {
    const int fd = mosquitto_socket(m_);
    if (fd < 0) return;
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_THIN_LINEAR_TIMEOUTS, &one, sizeof one);
    constexpr int kTcpRtoMaxMs = 44, kTcpRtoMinUs = 45;  // linux/tcp.h of 6.15
    const int min_us = o_.rto_min_ms * 1000, max_ms = o_.rto_max_ms;
    const bool ok = (o_.rto_min_ms <= 0 || setsockopt(fd, IPPROTO_TCP, kTcpRtoMinUs, &min_us, sizeof min_us) == 0) &&
                    (o_.rto_max_ms <= 0 || setsockopt(fd, IPPROTO_TCP, kTcpRtoMaxMs, &max_ms, sizeof max_ms) == 0);
    if (!ok && !rto_warned_) {
      rto_warned_ = true;
      std::fprintf(stderr, "mocap-bridge: this kernel cannot set a socket's retransmission timeouts (TCP_RTO_MIN_US, "
                           "TCP_RTO_MAX_MS: Linux 6.15); its defaults stay (see link/README.md, \"Lossy links\")\n");
    }
  }
  bool rto_warned_ = false;
  Clock::time_point lost_at_{};

  static void OnConnect(struct mosquitto*, void* self, int rc) {
    auto* b = static_cast<Bridge*>(self);
    b->connecting_ = false;
    if (rc != 0) {
      ++b->c_.connect_failures;
      b->last_error_ = std::string("broker refused: ") + mosquitto_connack_string(rc);
      b->Lost(b->last_error_);
      return;
    }
    b->connected_ = true;
    b->backoff_ms_ = 100;
    if (b->lost_at_ != Clock::time_point{})
      std::fprintf(stderr, "mocap-bridge: link back %.2f s after it was lost\n",
                   std::chrono::duration<double>(Clock::now() - b->lost_at_).count());
    ++b->c_.connects;
    const std::string sub = b->o_.role == "body" ? DownTopic(b->o_.site, b->o_.wearer, "#")
                                                 : "mocap/" + b->o_.site + "/up/+/#";
    mosquitto_subscribe(b->m_, nullptr, sub.c_str(), 1);
    if (b->o_.role == "body") mosquitto_subscribe(b->m_, nullptr, DownTopic(b->o_.site, kAllWearers, "#").c_str(), 1);
  }

  static void OnDisconnect(struct mosquitto*, void* self, int rc) {
    auto* b = static_cast<Bridge*>(self);
    if (b->connected_ || b->connecting_) b->Lost(rc ? "the broker went away" : "disconnected");
  }

  static void OnMessage(struct mosquitto*, void* self, const struct mosquitto_message* msg) {
    auto* b = static_cast<Bridge*>(self);
    ++b->c_.mqtt_in;
    const auto t = ParseTopic(b->o_.site, msg->topic ? msg->topic : "");
    if (!t || t->up != (b->o_.role == "base") || !channels::IsValidLcmChannel(t->channel) || msg->payloadlen < 0) {
      ++b->c_.refused_topic;
      return;
    }
    if (b->o_.role == "base" ? !MayComeFrom(t->channel, t->wearer, b->o_.prefix)
                             : t->channel != b->o_.prefix + "MOCAP/CMD") {
      ++b->c_.refused_channel;  // a body computer speaking for another wearer, or anything but a command down
      return;
    }
    if (!b->Authentic(b->verify_mqtt_.get(), t->channel, static_cast<const uint8_t*>(msg->payload),
                      static_cast<size_t>(msg->payloadlen), b->o_.role == "base" ? &b->c_.refused_auth_up : &b->c_.refused_auth_down))
      return;
    b->lcm_->publish(t->channel, msg->payload, static_cast<unsigned>(msg->payloadlen));
    ++b->c_.lcm_out;
    if (b->o_.role == "base" && (b->heard_.count(t->wearer) || b->heard_.size() < kMaxWearers))
      b->heard_[t->wearer] = Clock::now();  // the base's own clock: body computers' clocks may differ
  }

 public:
  static constexpr size_t kMaxWearers = 1000;
  /// base: each wearer heard from, and how long ago, s.
  std::map<std::string, double> LinkAges() const {
    std::map<std::string, double> out;
    const auto now = Clock::now();
    for (const auto& [w, t] : heard_) out[w] = std::chrono::duration<double>(now - t).count();
    return out;
  }

 private:
  std::map<std::string, Clock::time_point> heard_;

  // With a key: true when the message carries a valid MAC (forwarded unchanged, trailer and all).
  bool Authentic(Verifier* v, const std::string& channel, const uint8_t* data, size_t size, int64_t* refused) {
    if (!v) return true;
    size_t n = 0;
    const Verdict verdict = v->Verify(channel, data, size, &n);
    if (verdict == Verdict::kValid) return true;
    ++*refused;
    if (refused_logged_++ < 10 || refused_logged_ % 1000 == 0)  // throttled: a stranger cannot flood stderr
      std::fprintf(stderr, "mocap-bridge: not forwarded (%s) on %s (%lld so far)\n", VerdictName(verdict),
                   channel.substr(0, 128).c_str(), (long long)refused_logged_);
    return false;
  }
  std::unique_ptr<Verifier> verify_lcm_, verify_mqtt_;
  MessageAuth auth_;
  int64_t refused_logged_ = 0;

  Options o_;
  lcm::LCM* lcm_;
  struct mosquitto* m_ = nullptr;
  bool connected_ = false, connecting_ = false;
  Clock::time_point next_connect_{}, connect_deadline_{};
  int backoff_ms_ = 100;
  std::map<std::string, std::deque<Message>> state_;
  std::deque<std::string> state_order_;
  std::deque<Message> stream_, control_;
  Counters c_;
  std::string last_error_;
};

}  // namespace

int main(int argc, char** argv) {
  Bridge::Options o;
  std::string lcm_url, broker = "127.0.0.1:1883", up = "state,control";
  double duration = 0, status_s = 5, stale_s = 2;
  FlagParser flags("mocap-bridge",
                   "Forwards LCM channels between a local LCM group and an MQTT broker (libmosquitto), the\n"
                   "payload the LCM bytes unchanged (a site key's MAC included). --role body: this wearer's\n"
                   "channels up to mocap/<site>/up/<wearer>/<channel> (postures, fixes, health, node status:\n"
                   "QoS 0, latest wins under backpressure; command answers: QoS 1; with --up stream, the MARG\n"
                   "and RAW samples too, in order, bounded, oldest dropped), and the commands from\n"
                   "mocap/<site>/down/<wearer>/# and down/_all/# onto the local group. --role base: every\n"
                   "wearer's up/ topics onto the base's group (a wearer's channel only from its own topic),\n"
                   "and the base's MOCAP/CMD down to the wearer it names (or _all). Reconnects with backoff\n"
                   "(0.1 s doubling to 1 s); what it drops it counts. TLS (--cafile) and a credential\n"
                   "(--username, --password-file). Status on MOCAP/NODE/bridge-<name> and stderr.");
  flags.AddExit(exit_code::kOk, "stopped (signal or --duration)");
  flags.AddExit(exit_code::kFailure, "cannot open LCM or set up the MQTT client");
  flags.AddExit(exit_code::kUsage, "bad flags");
  flags.AddString("role", 0, &o.role, "body|base", "which end (default body)");
  flags.AddString("site", 0, &o.site, "NAME", "the site's name in the topics (default site)");
  flags.AddString("wearer", 'w', &o.wearer, "NAME", "body: the wearer this body computer carries");
  flags.AddString("lcm-url", 'l', &lcm_url, "URL", "the local LCM group (default $LCM_DEFAULT_URL)");
  flags.AddString("prefix", 0, &o.prefix, "TEXT", "channel prefix");
  flags.AddString("broker", 'b', &broker, "HOST[:PORT]", "the MQTT broker (default 127.0.0.1:1883; 8883 usual with TLS)");
  flags.AddString("client-id", 0, &o.client_id, "ID", "MQTT client id (default: bridge-<role>-<wearer>)");
  flags.AddString("cafile", 0, &o.cafile, "FILE", "TLS: the CA certificate the broker's certificate must chain to");
  flags.AddString("certfile", 0, &o.certfile, "FILE", "TLS: a client certificate (with --keyfile)");
  flags.AddString("keyfile", 0, &o.keyfile, "FILE", "TLS: the client certificate's key");
  flags.AddString("username", 'u', &o.username, "NAME", "the broker credential's user name");
  flags.AddString("password-file", 0, &o.password_file, "FILE", "its password (a file of mode 0600)");
  flags.AddString("key", 'k', &o.key_file, "FILE",
                  "the site key ([siphash|blake2b] 64 hex digits, a file of mode 0600): forward only messages with its valid MAC, both\n"
                  "ways (the rest counted: refused_auth_up/down, auth_missing/bad_mac/replayed); sign its own status");
  int state_depth = 2;
  flags.AddInt("state-depth", 0, &state_depth,
               "the newest N messages of a state channel (postures, fixes, health) held while the link is busy;\n"
               "older ones are superseded, counted, never sent; 1 = only the newest, 1..100 (default 2)");
  flags.AddInt("rto-min", 0, &o.rto_min_ms, "ms: the MQTT socket's shortest retransmission timeout, 0 = the kernel's (default 20)");
  flags.AddInt("rto-max", 0, &o.rto_max_ms, "ms: its longest, so a returning link is found within it, 0 = the kernel's (default 1000)");
  flags.AddInt("connect-timeout", 0, &o.connect_timeout_s, "s: a connection not accepted within this is tried again (default 10)");
  flags.AddString("up", 0, &up, "CLASSES", "body: the classes sent up, of state,control,stream (default state,control)");
  flags.AddDouble("stale", 0, &stale_s, "base: a wearer silent this many seconds is reported stale (default 2)");
  flags.AddDouble("duration", 0, &duration, "stop after this many seconds (default 0: until SIGINT/SIGTERM)");
  flags.AddDouble("status", 0, &status_s, "seconds between status lines and node status messages, 0 = none (default 5)");
  try {
    if (!flags.ParseOrExit(argc, argv).empty()) throw FlagError("no arguments expected");
    if (o.role != "body" && o.role != "base") throw FlagError("--role: body or base, got '" + o.role + "'");
    if (o.role == "body" && !channels::IsValidWearerName(o.wearer)) throw FlagError("--wearer: a body computer needs its wearer's name");
    if (!channels::IsValidWearerName(o.site)) throw FlagError("--site: letters, digits, '_' and '-'");
    const auto colon = broker.rfind(':');
    o.host = colon == std::string::npos ? broker : broker.substr(0, colon);
    if (colon != std::string::npos && (!ParseInteger(broker.substr(colon + 1), &o.port) || o.port < 1 || o.port > 65535))
      throw FlagError("--broker: HOST[:PORT] with a port 1..65535");
    if (o.host.empty()) throw FlagError("--broker: no host");
    o.up.clear();
    std::stringstream ss(up);
    for (std::string c; std::getline(ss, c, ',');) {
      if (c == "state") o.up.insert(ChannelClass::kState);
      else if (c == "control") o.up.insert(ChannelClass::kControl);
      else if (c == "stream") o.up.insert(ChannelClass::kStream);
      else if (!c.empty()) throw FlagError("--up: '" + c + "' is not state, control or stream");
    }
    if (o.certfile.empty() != o.keyfile.empty()) throw FlagError("--certfile and --keyfile go together");
    if (!o.key_file.empty()) {
      try {
        ParseSiteKey(io::ReadSecretFile(o.key_file));  // (the bridge reads it again: fail here, with the flag's name)
      } catch (const std::exception& e) {
        throw FlagError(std::string("--key: ") + e.what());
      }
    }
    if (!(duration >= 0) || !(status_s >= 0)) throw FlagError("--duration and --status: 0 or more seconds");
    if (!(stale_s > 0)) throw FlagError("--stale: a positive number of seconds");
    if (o.rto_min_ms < 0 || o.rto_min_ms > 10000) throw FlagError("--rto-min: 0..10000 ms");
    if (state_depth < 1 || state_depth > 100) throw FlagError("--state-depth: 1..100");
    o.state_depth = static_cast<size_t>(state_depth);
    if (o.rto_max_ms != 0 && (o.rto_max_ms < 100 || o.rto_max_ms > 120000)) throw FlagError("--rto-max: 0 or 100..120000 ms");
    if (o.connect_timeout_s < 1 || o.connect_timeout_s > 300) throw FlagError("--connect-timeout: 1..300 s");
    if (o.client_id.empty()) o.client_id = "bridge-" + o.role + (o.wearer.empty() ? "" : "-" + o.wearer);
  } catch (const std::exception& e) {
    std::cerr << "mocap-bridge: " << e.what() << "\n";
    return exit_code::kUsage;
  }
  lcm_url = io::LcmUrlOrDefault(lcm_url);
  lcm::LCM lcm(lcm_url);
  if (!lcm.good()) {
    std::cerr << "mocap-bridge: cannot open LCM " << lcm_url << "\n";
    return exit_code::kFailure;
  }
  std::unique_ptr<Bridge> bridge;
  try {
    bridge = std::make_unique<Bridge>(o, &lcm);
  } catch (const std::exception& e) {
    std::cerr << "mocap-bridge: " << e.what() << "\n";
    return exit_code::kFailure;
  }
  io::UdpmAddress ua;
  std::unique_ptr<io::UdpmReceiver> rx;
  try {
    if (io::ParseUdpmUrl(lcm_url, &ua)) {
      if (ua.recv_buf_size == 0) ua.recv_buf_size = 4 << 20;
      rx = std::make_unique<io::UdpmReceiver>(ua);
    }
  } catch (const std::exception& e) {
    std::cerr << "mocap-bridge: " << e.what() << "\n";
    return exit_code::kFailure;
  }
  struct Sub {
    Bridge* b;
    void Handle(const lcm::ReceiveBuffer* r, const std::string& ch) {
      b->FromLcm(ch, static_cast<const uint8_t*>(r->data), r->data_size);
    }
  } sub{bridge.get()};
  if (!rx) lcm.subscribe(".*", &Sub::Handle, &sub);
  const io::UdpmReceiver::Handler on = [&](const std::string& ch, const uint8_t* data, int size) {
    if (size >= 0) bridge->FromLcm(ch, data, static_cast<size_t>(size));
  };
  signal(SIGINT, OnSignal);
  signal(SIGTERM, OnSignal);
  signal(SIGPIPE, SIG_IGN);
  const std::string name = "bridge-" + o.role + (o.wearer.empty() ? "" : "-" + o.wearer);
  std::fprintf(stderr, "mocap-bridge: %s of site %s, LCM %s <-> MQTT %s:%d%s\n", o.role.c_str(), o.site.c_str(), lcm_url.c_str(),
               o.host.c_str(), o.port, o.cafile.empty() ? "" : " (TLS)");
  const auto start = Clock::now();
  auto status_at = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(status_s));
  const auto report = [&](bool final) {
    const Counters& c = bridge->counters();
    std::fprintf(stderr,
                 "mocap-bridge: %s%s: LCM in %lld, sent %lld, superseded %lld, dropped %lld full / %lld disconnected, "
                 "MQTT in %lld, LCM out %lld, refused %lld topic / %lld channel, connects %lld, disconnects %lld, "
                 "connect failures %lld, refused auth %lld up / %lld down, queued %zu%s%s\n",
                 final ? "stop: " : "", bridge->connected() ? "connected" : "NOT CONNECTED", (long long)c.lcm_in,
                 (long long)c.sent, (long long)c.superseded, (long long)c.dropped_full, (long long)c.dropped_disconnected,
                 (long long)c.mqtt_in, (long long)c.lcm_out, (long long)c.refused_topic, (long long)c.refused_channel,
                 (long long)c.connects, (long long)c.disconnects, (long long)c.connect_failures,
                 (long long)c.refused_auth_up, (long long)c.refused_auth_down, bridge->queued(),
                 bridge->last_error().empty() ? "" : ", last error: ", bridge->last_error().c_str());
    node_status_t n;
    n.utime = io::NowUtime();
    n.node = name;
    n.pid = static_cast<int32_t>(getpid());
    n.state = bridge->connected() ? 0 : 2;
    const std::pair<const char*, int64_t> kv[] = {
        {"lcm_in", c.lcm_in}, {"sent", c.sent}, {"superseded", c.superseded}, {"dropped_full", c.dropped_full},
        {"dropped_disconnected", c.dropped_disconnected}, {"mqtt_in", c.mqtt_in}, {"lcm_out", c.lcm_out},
        {"refused_topic", c.refused_topic}, {"refused_channel", c.refused_channel}, {"connects", c.connects},
        {"disconnects", c.disconnects}, {"connect_failures", c.connect_failures}, {"publish_errors", c.publish_errors},
        {"queued", static_cast<int64_t>(bridge->queued())}, {"refused_auth_up", c.refused_auth_up},
        {"refused_auth_down", c.refused_auth_down}};
    for (const auto& [k, v] : kv) {
      n.counter_names.push_back(k);
      n.counter_values.push_back(v);
    }
    if (bridge->auth().enabled()) {
      const Verifier::Counts a = bridge->auth_counts();
      const std::pair<const char*, uint64_t> av[] = {{"auth_valid", a.valid}, {"auth_missing", a.missing}, {"auth_bad_mac", a.bad_mac},
                                                     {"auth_replayed", a.replayed}, {"auth_too_many_senders", a.too_many_senders}};
      for (const auto& [k, v] : av) {
        n.counter_names.push_back(k);
        n.counter_values.push_back(static_cast<int64_t>(v));
      }
    }
    // base: every wearer's link, by its age on this clock; the stale ones named.
    std::string stale;
    int64_t n_stale = 0;
    for (const auto& [w, age] : bridge->LinkAges()) {
      n.counter_names.push_back("link_age_ms/" + w);
      n.counter_values.push_back(static_cast<int64_t>(age * 1000));
      if (age > stale_s) {
        ++n_stale;
        stale += (stale.empty() ? "" : " ") + w;
      }
    }
    if (o.role == "base") {
      n.counter_names.push_back("wearers_stale");
      n.counter_values.push_back(n_stale);
      if (!stale.empty()) {
        std::fprintf(stderr, "mocap-bridge: stale (no message for %.0f s): %s\n", stale_s, stale.c_str());
        n.state = 2;
      }
    }
    n.num_counters = static_cast<int32_t>(n.counter_names.size());
    n.last_error = bridge->last_error();
    const std::string ch = channels::NodeStatus(name, o.prefix);
    const std::string bytes = bridge->auth().Encode(ch, n);
    lcm.publish(ch, bytes.data(), static_cast<unsigned>(bytes.size()));
  };
  while (!g_stop) {
    const auto now = Clock::now();
    if (duration > 0 && now - start >= std::chrono::duration<double>(duration)) break;
    if (rx) {
      pollfd p{rx->fd(), POLLIN, 0};
      if (poll(&p, 1, 0) > 0) rx->Drain(on, 100000);
    } else {
      while (lcm.handleTimeout(0) > 0) {
      }
    }
    bridge->Step(5);
    if (status_s > 0 && now >= status_at) {
      report(false);
      status_at += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(status_s));
    }
  }
  report(true);
  return exit_code::kOk;
}
