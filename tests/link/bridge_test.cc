// mocap-bridge with a real mosquitto, in a private network namespace (ctest runs this binary
// under unshare -n): two LCM groups (a body computer's and the base's) joined through the broker.
// Both ways; a wearer's channel from another wearer's topic refused; latest wins while the broker
// stalls; back after the broker is killed and restarted; TLS, credentials and the ACL.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <fstream>
#include <map>

#include "mocap/body_posture_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/io/netns.h"
#include "mocap/link/topics.h"
#include "support/process.h"

namespace mocap::link {
namespace {

struct Rx {
  std::map<std::string, std::vector<std::string>> got;  // channel -> payloads
  void Handle(const lcm::ReceiveBuffer* rb, const std::string& ch) {
    got[ch].emplace_back(static_cast<const char*>(rb->data), rb->data_size);
  }
};

std::string Posture(const std::string& wearer, int64_t seq) {
  body_posture_t p{};
  p.utime = 1000000 + seq;
  p.seq = seq;
  p.wearer = wearer;
  std::string b(static_cast<size_t>(p.getEncodedSize()), '\0');
  p.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

int64_t SeqOf(const std::string& bytes) {
  body_posture_t p;
  return p.decode(bytes.data(), 0, static_cast<int>(bytes.size())) > 0 ? p.seq : -1;
}

void Pump(lcm::LCM& lcm, int ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (std::chrono::steady_clock::now() < end) lcm.handleTimeout(5);
}

template <class Pred>
bool PumpUntil(lcm::LCM& a, lcm::LCM& b, Pred done, int max_ms) {
  for (int t = 0; t < max_ms / 10; ++t) {
    a.handleTimeout(5);
    b.handleTimeout(5);
    if (done()) return true;
  }
  return done();
}

std::string Dir() {
  static std::string d = [] {
    char t[] = "/tmp/mocap_bridge_test_XXXXXX";
    return std::string(mkdtemp(t));
  }();
  return d;
}

test::Proc Broker(const std::string& conf, const std::string& name) {
  const test::Proc p = test::Spawn("mosquitto", {"-c", conf}, Dir() + "/" + name + ".txt");
  test::WaitForText(Dir() + "/" + name + ".txt", "running", 10);
  return p;
}

TEST(Bridge, BothWaysLatestWinsAndBackAfterTheBrokerRestarts) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace (see tests/CMakeLists.txt)";
  const std::string conf = Dir() + "/plain.conf";
  std::ofstream(conf) << "listener 18831 127.0.0.1\nallow_anonymous true\nlog_type all\n";
  test::Proc broker = Broker(conf, "broker1");
  // Deep receive buffers: the base republishes what the broker held as one burst.
  const std::string body_url = "udpm://239.255.76.67:7741?ttl=0&recv_buf_size=16777216",
                    base_url = "udpm://239.255.76.68:7742?ttl=0&recv_buf_size=16777216";
  lcm::LCM body(body_url), base(base_url);
  ASSERT_TRUE(body.good() && base.good());
  Rx at_body, at_base;
  body.subscribe("MOCAP/CMD", &Rx::Handle, &at_body);
  base.subscribe("MOCAP/.*", &Rx::Handle, &at_base)->setQueueCapacity(100000);
  const test::Proc bb = test::Spawn(MOCAP_BRIDGE_BIN, {"--role", "body", "--wearer", "ann", "--site", "t", "-l", body_url,
                                                       "--broker", "127.0.0.1:18831", "--status", "0"},
                                    Dir() + "/body.txt");
  const test::Proc bs = test::Spawn(MOCAP_BRIDGE_BIN, {"--role", "base", "--site", "t", "-l", base_url, "--broker",
                                                       "127.0.0.1:18831", "--status", "0.25", "--stale", "1"},
                                    Dir() + "/base.txt");
  // Up: postures published on the body's group reach the base's, byte for byte.
  int64_t seq = 0;
  ASSERT_TRUE(PumpUntil(body, base, [&] {
    const std::string p = Posture("ann", ++seq);
    body.publish("MOCAP/ann/POSTURE", p.data(), static_cast<unsigned>(p.size()));
    return at_base.got["MOCAP/ann/POSTURE"].size() >= 5;
  }, 20000)) << test::Slurp(Dir() + "/body.txt") << test::Slurp(Dir() + "/base.txt");
  EXPECT_EQ(at_base.got["MOCAP/ann/POSTURE"].back(), Posture("ann", SeqOf(at_base.got["MOCAP/ann/POSTURE"].back())));
  // A posture of bob on ann's body computer goes up under ann's topic: the base refuses it.
  const std::string bob = Posture("bob", 1);
  body.publish("MOCAP/bob/POSTURE", bob.data(), static_cast<unsigned>(bob.size()));
  // Down: a command for ann, and one for every wearer, reach the body's group.
  command_t c{};
  c.command_id = 77;
  c.wearer = "ann";
  c.command = command_t::CMD_RESET_FILTERS;
  base.publish("MOCAP/CMD", &c);
  c.command_id = 78;
  c.wearer = "";
  base.publish("MOCAP/CMD", &c);
  ASSERT_TRUE(PumpUntil(body, base, [&] { return at_body.got["MOCAP/CMD"].size() >= 2; }, 10000))
      << test::Slurp(Dir() + "/base.txt");
  Pump(base, 300);
  EXPECT_EQ(at_base.got.count("MOCAP/bob/POSTURE"), 0u);

  // The broker stalls (SIGSTOP): 20000 postures on the body's group meanwhile. Latest wins: the
  // base gets far fewer, and the newest.
  kill(broker.pid, SIGSTOP);
  const size_t before = at_base.got["MOCAP/ann/POSTURE"].size();
  for (int i = 0; i < 20000; ++i) {
    const std::string p = Posture("ann", ++seq);
    body.publish("MOCAP/ann/POSTURE", p.data(), static_cast<unsigned>(p.size()));
    if (i % 100 == 0) base.handleTimeout(0);
  }
  kill(broker.pid, SIGCONT);
  // The burst is larger than the bridge's receive buffer (8 MB granted of 16): a loaded machine that
  // runs the bridge late loses some of it in the kernel, the burst's last among them at worst. So the
  // posture that must come through is the next one, published once the bridge has caught up: the
  // newest, after everything the stall held back.
  Pump(base, 300);
  const std::string last = Posture("ann", ++seq);
  body.publish("MOCAP/ann/POSTURE", last.data(), static_cast<unsigned>(last.size()));
  const int64_t newest = seq;
  ASSERT_TRUE(PumpUntil(body, base, [&] {
    return SeqOf(at_base.got["MOCAP/ann/POSTURE"].back()) == newest;
  }, 30000)) << test::Slurp(Dir() + "/body.txt");
  const size_t during = at_base.got["MOCAP/ann/POSTURE"].size() - before;
  EXPECT_LT(during, 20001u) << "nothing superseded";
  std::printf("broker stalled: %zu of 20000 postures delivered, the newest among them\n", during);

  // ann's link goes away (her bridge stopped): the base reports her stale, then she is back.
  kill(bb.pid, SIGSTOP);
  Pump(base, 1500);
  // A bounded wait for the report (a loaded machine may run the base's status tick late).
  EXPECT_TRUE(test::WaitForText(Dir() + "/base.txt", "stale (no message for 1 s): ann", 30)) << test::Slurp(Dir() + "/base.txt");
  kill(bb.pid, SIGCONT);
  {
    const size_t n0 = at_base.got["MOCAP/ann/POSTURE"].size();
    ASSERT_TRUE(PumpUntil(body, base, [&] {
      const std::string p = Posture("ann", ++seq);
      body.publish("MOCAP/ann/POSTURE", p.data(), static_cast<unsigned>(p.size()));
      return at_base.got["MOCAP/ann/POSTURE"].size() > n0 + 5;
    }, 20000));
  }

  // The broker is killed and comes back on the same port: postures flow again.
  kill(broker.pid, SIGKILL);
  test::Wait(broker, 10);
  for (int i = 0; i < 50; ++i) {
    const std::string p = Posture("ann", ++seq);
    body.publish("MOCAP/ann/POSTURE", p.data(), static_cast<unsigned>(p.size()));
    Pump(base, 10);
  }
  broker = Broker(conf, "broker2");
  const auto back = std::chrono::steady_clock::now();
  const size_t had = at_base.got["MOCAP/ann/POSTURE"].size();
  ASSERT_TRUE(PumpUntil(body, base, [&] {
    const std::string p = Posture("ann", ++seq);
    body.publish("MOCAP/ann/POSTURE", p.data(), static_cast<unsigned>(p.size()));
    return at_base.got["MOCAP/ann/POSTURE"].size() > had + 5;
  }, 30000)) << test::Slurp(Dir() + "/body.txt");
  std::printf("postures flow again %.2f s after the broker's restart\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - back).count());
  kill(bb.pid, SIGTERM);
  kill(bs.pid, SIGTERM);
  EXPECT_EQ(test::Wait(bb, 10), 0);
  EXPECT_EQ(test::Wait(bs, 10), 0);
  const std::string body_out = test::Slurp(Dir() + "/body.txt"), base_out = test::Slurp(Dir() + "/base.txt");
  EXPECT_EQ(body_out.find("superseded 0,"), std::string::npos) << body_out;
  EXPECT_NE(body_out.find("disconnects 1,"), std::string::npos) << body_out;
  EXPECT_NE(base_out.find("refused 0 topic / 1 channel"), std::string::npos) << base_out;
  kill(broker.pid, SIGTERM);
  test::Wait(broker, 10);
}

int Sh(const std::string& cmd) { return std::system((cmd + " >>" + Dir() + "/setup.txt 2>&1").c_str()); }

TEST(Bridge, TlsCredentialsAndTheAclRefuseStrangers) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace (see tests/CMakeLists.txt)";
  const std::string d = Dir();
  // A CA and the broker's certificate (for 127.0.0.1), made here with openssl.
  ASSERT_EQ(Sh("openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=mocap-test-ca -keyout " + d + "/ca.key -out " + d +
                "/ca.crt"), 0);
  ASSERT_EQ(Sh("openssl req -newkey rsa:2048 -nodes -subj /CN=127.0.0.1 -keyout " + d + "/server.key -out " + d + "/server.csr"), 0);
  std::ofstream(d + "/san.ext") << "subjectAltName=IP:127.0.0.1\n";
  ASSERT_EQ(Sh("openssl x509 -req -in " + d + "/server.csr -CA " + d + "/ca.crt -CAkey " + d + "/ca.key -CAcreateserial -days 2 -extfile " +
                d + "/san.ext -out " + d + "/server.crt"), 0);
  // A credential per body computer and the base's; the ACL.
  ASSERT_EQ(Sh("mosquitto_passwd -c -b " + d + "/passwd body-ann ann-secret"), 0);
  ASSERT_EQ(Sh("mosquitto_passwd -b " + d + "/passwd body-bob bob-secret"), 0);
  ASSERT_EQ(Sh("mosquitto_passwd -b " + d + "/passwd base base-secret"), 0);
  std::ofstream(d + "/acl") << "user base\ntopic readwrite mocap/s/#\n\n"
                               "pattern write mocap/s/up/%u/#\n"
                               "user body-ann\ntopic write mocap/s/up/ann/#\ntopic read mocap/s/down/ann/#\ntopic read mocap/s/down/_all/#\n"
                               "user body-bob\ntopic write mocap/s/up/bob/#\ntopic read mocap/s/down/bob/#\ntopic read mocap/s/down/_all/#\n";
  std::ofstream(d + "/tls.conf") << "user root\nlistener 18832 127.0.0.1\ncafile " << d << "/ca.crt\ncertfile " << d << "/server.crt\nkeyfile " << d
                                 << "/server.key\nallow_anonymous false\npassword_file " << d << "/passwd\nacl_file " << d << "/acl\nlog_type all\n";
  for (const char* f : {"ann.pw", "bob.pw", "base.pw", "wrong.pw"}) {
    const std::string pw = std::string(f) == "ann.pw" ? "ann-secret" : std::string(f) == "bob.pw" ? "bob-secret"
                           : std::string(f) == "base.pw" ? "base-secret" : "guess";
    std::ofstream(d + "/" + f) << pw << "\n";
    chmod((d + "/" + f).c_str(), 0600);
  }
  const test::Proc broker = Broker(d + "/tls.conf", "tls_broker");
  const std::string body_url = "udpm://239.255.76.67:7751?ttl=0", base_url = "udpm://239.255.76.68:7752?ttl=0";
  lcm::LCM body(body_url), base(base_url);
  Rx at_base;
  base.subscribe("MOCAP/.*", &Rx::Handle, &at_base);
  const std::vector<std::string> tls = {"--broker", "127.0.0.1:18832", "--cafile", d + "/ca.crt", "--site", "s", "--status", "1"};
  auto args = [&](std::vector<std::string> a) {
    a.insert(a.end(), tls.begin(), tls.end());
    return a;
  };
  const test::Proc base_b = test::Spawn(MOCAP_BRIDGE_BIN, args({"--role", "base", "-l", base_url, "-u", "base", "--password-file",
                                                                d + "/base.pw"}), d + "/tls_base.txt");
  const test::Proc ann = test::Spawn(MOCAP_BRIDGE_BIN, args({"--role", "body", "--wearer", "ann", "-l", body_url, "-u", "body-ann",
                                                             "--password-file", d + "/ann.pw"}), d + "/tls_ann.txt");
  // A wrong password: refused by the broker, nothing crosses; its bridge says so.
  const test::Proc wrong = test::Spawn(MOCAP_BRIDGE_BIN, args({"--role", "body", "--wearer", "eve", "-l", body_url, "-u", "body-bob",
                                                               "--password-file", d + "/wrong.pw", "--duration", "3"}), d + "/tls_wrong.txt");
  int64_t seq = 0;
  ASSERT_TRUE(PumpUntil(body, base, [&] {
    const std::string p = Posture("ann", ++seq);
    body.publish("MOCAP/ann/POSTURE", p.data(), static_cast<unsigned>(p.size()));
    return at_base.got["MOCAP/ann/POSTURE"].size() >= 3;
  }, 20000)) << test::Slurp(d + "/tls_ann.txt") << test::Slurp(d + "/tls_base.txt");
  EXPECT_EQ(test::Wait(wrong, 20), 0);
  EXPECT_NE(test::Slurp(d + "/tls_wrong.txt").find("not authorised"), std::string::npos) << test::Slurp(d + "/tls_wrong.txt");
  EXPECT_EQ(at_base.got.count("MOCAP/eve/POSTURE"), 0u);
  // ann's credential publishing on bob's topic: the ACL drops it at the broker.
  const std::string bobs = d + "/bob_posture.bin";
  {
    std::ofstream(bobs, std::ios::binary) << Posture("bob", 5);
  }
  EXPECT_EQ(Sh("mosquitto_pub -h 127.0.0.1 -p 18832 --cafile " + d + "/ca.crt -u body-ann -P ann-secret -t mocap/s/up/bob/MOCAP/bob/POSTURE -f " + bobs),
            0);
  // Without TLS to the TLS listener: no connection.
  EXPECT_NE(Sh("mosquitto_pub -h 127.0.0.1 -p 18832 -u body-ann -P ann-secret -t mocap/s/up/ann/x -m x"), 0);
  // Without a credential: refused.
  EXPECT_NE(Sh("mosquitto_pub -h 127.0.0.1 -p 18832 --cafile " + d + "/ca.crt -t mocap/s/up/ann/x -m x"), 0);
  Pump(base, 1500);
  EXPECT_EQ(at_base.got.count("MOCAP/bob/POSTURE"), 0u) << "the ACL let ann publish bob's topic";
  kill(ann.pid, SIGTERM);
  kill(base_b.pid, SIGTERM);
  EXPECT_EQ(test::Wait(ann, 10), 0);
  EXPECT_EQ(test::Wait(base_b, 10), 0);
  kill(broker.pid, SIGTERM);
  test::Wait(broker, 10);
}

}  // namespace
}  // namespace mocap::link
