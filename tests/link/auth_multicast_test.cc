// The site key on a live LCM group (real udpm:// multicast; ctest runs this binary inside a
// private network namespace): mocap-sensord and mocap-fusiond sign what they publish and refuse
// what they receive without a valid MAC. Injected on the group, each counted where a person sees
// it (fusiond's node status): an unsigned sample, a replay of a signed one, one signed with
// another key; a command from mocap-cmd without the key is refused by both daemons (no answer),
// with the key it is carried out and answered. A key file others can read stops a daemon at the
// start, naming the key. Stock tools: lcm-logger records the signed traffic and mocap-export
// reads its postures (the decoders ignore the trailer).
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <fstream>
#include <map>

#include "mocap/io/netns.h"
#include "mocap/link/auth.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/node_status_t.hpp"
#include "support/process.h"

namespace mocap::link {
namespace {

const char* kKey = "0f1e2d3c4b5a69788796a5b4c3d2e1f00f1e2d3c4b5a69788796a5b4c3d2e1f0\n";
const char* kOtherKey = "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\n";

std::string WriteKey(const std::string& path, const char* text, mode_t mode) {
  std::ofstream(path) << text;
  chmod(path.c_str(), mode);
  return path;
}

struct Tap {
  std::vector<std::string> marg;                 // signed MARG messages, as received
  std::map<std::string, int64_t> fusiond;        // fusiond's newest node-status counters
  void Raw(const lcm::ReceiveBuffer* rb, const std::string& ch) {
    const std::string bytes(static_cast<const char*>(rb->data), rb->data_size);
    if (ch.size() > 5 && ch.compare(ch.size() - 5, 5, "/MARG") == 0) {
      marg.push_back(bytes);
      return;
    }
    node_status_t n;  // signed: lcm-gen's decoder reads the payload and ignores the trailer
    if (n.decode(rb->data, 0, static_cast<int>(rb->data_size)) < 0 || n.node != "fusiond") return;
    for (int i = 0; i < n.num_counters; ++i) fusiond[n.counter_names[static_cast<size_t>(i)]] = n.counter_values[static_cast<size_t>(i)];
  }
};

TEST(AuthLive, TheSiteKeyRefusesStrangersOnTheGroup) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "runs only in a private network namespace (see tests/CMakeLists.txt)";
  char dir[] = "/tmp/mocap_auth_live_XXXXXX";
  ASSERT_TRUE(mkdtemp(dir));
  const std::string d = dir, url = "udpm://239.255.76.67:7721?ttl=0&recv_buf_size=4194304";
  const std::string key = WriteKey(d + "/site.key", kKey, 0600);
  const std::string loose = WriteKey(d + "/loose.key", kKey, 0644);

  // A key others can read: refused at the start, the key named.
  const test::Proc bad = test::Spawn(MOCAP_SENSORD_BIN, {"--lcm-url", url, "--wearer", "ann", "--segment", "l_shank",
                                                         "--set", "auth_key_file=" + loose, "--duration", "2"},
                                     d + "/bad.txt");
  EXPECT_EQ(test::Wait(bad, 20), 2);
  EXPECT_NE(test::Slurp(d + "/bad.txt").find("auth_key_file"), std::string::npos) << test::Slurp(d + "/bad.txt");
  EXPECT_NE(test::Slurp(d + "/bad.txt").find("chmod 600"), std::string::npos) << test::Slurp(d + "/bad.txt");

  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  Tap tap;
  lcm.subscribe("MOCAP/ann/l_shank/MARG", &Tap::Raw, &tap)->setQueueCapacity(10000);
  lcm.subscribe("MOCAP/NODE/fusiond", &Tap::Raw, &tap);
  const test::Proc logger = test::Spawn("lcm-logger", {"--lcm-url=" + url, "-f", d + "/session.lcmlog"}, d + "/logger.txt");
  const test::Proc sensord = test::Spawn(MOCAP_SENSORD_BIN, {"--lcm-url", url, "--wearer", "ann", "--segment", "l_shank",
                                                             "--set", "auth_key_file=" + key}, d + "/sensord.txt");
  const test::Proc fusiond = test::Spawn(MOCAP_FUSIOND_BIN, {"--lcm-url", url, "--wearers", "ann", "--set",
                                                             "auth_key_file=" + key, "--set", "health_period=0.2"},
                                         d + "/fusiond.txt");
  // Wait (bounded) for signed samples and fusiond's status.
  for (int i = 0; i < 400 && (tap.marg.size() < 50 || !tap.fusiond.count("auth_valid")); ++i) lcm.handleTimeout(25);
  ASSERT_GE(tap.marg.size(), 50u) << test::Slurp(d + "/sensord.txt");
  ASSERT_TRUE(tap.fusiond.count("auth_valid")) << test::Slurp(d + "/fusiond.txt");
  // Each sample carries a trailer, and the stock decoder reads it.
  marg_sample_t m;
  ASSERT_GT(m.decode(tap.marg[10].data(), 0, static_cast<int>(tap.marg[10].size())), 0);
  EXPECT_EQ(static_cast<size_t>(m.getEncodedSize()) + TrailerSize(Mac::kSipHash), tap.marg[10].size());
  EXPECT_EQ(m.wearer, "ann");

  // The strangers: an unsigned sample, a replay of a signed one, one signed with another key.
  marg_sample_t fake = m;
  fake.seq += 1000000;
  lcm.publish("MOCAP/ann/l_shank/MARG", &fake);
  lcm.publish("MOCAP/ann/l_shank/MARG", tap.marg[10].data(), static_cast<unsigned>(tap.marg[10].size()));
  Signer wrong(ParseSiteKey(kOtherKey), SenderId("sensord/ann/l_shank"), 1ull << 62);
  std::string raw(static_cast<size_t>(fake.getEncodedSize()), '\0');
  fake.encode(raw.data(), 0, static_cast<int>(raw.size()));
  const std::string forged = wrong.Sign("MOCAP/ann/l_shank/MARG", raw);
  lcm.publish("MOCAP/ann/l_shank/MARG", forged.data(), static_cast<unsigned>(forged.size()));
  // A command without the key: neither daemon answers (mocap-cmd exits 1); with it: fusiond
  // resets the wearer's filters and its signed answer counts.
  const test::Proc cmd1 = test::Spawn(MOCAP_CMD_BIN, {"capture-reference-pose", "-l", url, "--wearer", "ann", "--timeout", "1.5"},
                                      d + "/cmd1.txt");
  EXPECT_EQ(test::Wait(cmd1, 30), 1) << test::Slurp(d + "/cmd1.txt");
  const test::Proc cmd2 = test::Spawn(MOCAP_CMD_BIN, {"reset-filters", "-l", url, "--wearer", "ann", "--timeout", "10",
                                                      "--key", key},
                                      d + "/cmd2.txt");
  EXPECT_EQ(test::Wait(cmd2, 30), 0) << test::Slurp(d + "/cmd2.txt");
  EXPECT_NE(test::Slurp(d + "/cmd2.txt").find("ok fusiond"), std::string::npos) << test::Slurp(d + "/cmd2.txt");
  // fusiond's counters (a bounded wait for the status that includes them).
  for (int i = 0; i < 20000 && tap.fusiond["commands"] < 1; ++i) lcm.handleTimeout(10);
  EXPECT_EQ(tap.fusiond["auth_missing"], 2) << "the unsigned sample and the unsigned command";
  EXPECT_EQ(tap.fusiond["auth_replayed"], 1);
  EXPECT_EQ(tap.fusiond["auth_bad_mac"], 1);
  EXPECT_GT(tap.fusiond["auth_valid"], 50);
  EXPECT_GE(tap.fusiond["commands"], 1);
  kill(sensord.pid, SIGTERM);
  kill(fusiond.pid, SIGTERM);
  EXPECT_EQ(test::Wait(sensord, 20), 0);
  EXPECT_EQ(test::Wait(fusiond, 20), 0);
  const std::string sensord_out = test::Slurp(d + "/sensord.txt");
  EXPECT_NE(sensord_out.find("command refused: no trailer"), std::string::npos) << sensord_out;
  kill(logger.pid, SIGINT);
  test::Wait(logger, 20);
  // The recorded log of signed traffic reads with the stock decoders.
  const test::Proc exp = test::Spawn(MOCAP_EXPORT_BIN, {"-i", d + "/session.lcmlog", "--csv", d + "/p.csv"}, d + "/export.txt");
  EXPECT_EQ(test::Wait(exp, 60), 0) << test::Slurp(d + "/export.txt");
  EXPECT_EQ(test::Slurp(d + "/export.txt").find("undecodable"), std::string::npos) << test::Slurp(d + "/export.txt");
  EXPECT_NE(test::Slurp(d + "/p.csv").find(",ann,l_shank,"), std::string::npos);

  // lcm-logplayer plays the signed log back with every trailer intact: a receiver with the key that
  // starts now takes each signed message once; one that saw them live refuses every one (replays).
  for (int i = 0; i < 50; ++i) lcm.handleTimeout(10);  // (what is still queued)
  Verifier live(ParseSiteKey(kKey)), fresh(ParseSiteKey(kKey));
  size_t n = 0;
  for (const std::string& b : tap.marg) live.Verify("MOCAP/ann/l_shank/MARG", reinterpret_cast<const uint8_t*>(b.data()), b.size(), &n);
  const uint64_t live_valid = live.counts().valid;
  ASSERT_GT(live_valid, 50u);
  const size_t before = tap.marg.size();
  const test::Proc player = test::Spawn("lcm-logplayer", {"-l", url, "-s", "4", d + "/session.lcmlog"}, d + "/player.txt");
  int rc = -3;  // (pumping the group while it plays; bounded: 60 s)
  for (int i = 0, st = 0; i < 6000 && rc == -3; ++i) {
    lcm.handleTimeout(10);
    if (waitpid(player.pid, &st, WNOHANG) == player.pid) rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  if (rc == -3) rc = test::Wait(player, 1);
  EXPECT_EQ(rc, 0) << test::Slurp(d + "/player.txt");
  for (int i = 0; i < 50; ++i) lcm.handleTimeout(10);
  ASSERT_GT(tap.marg.size(), before + 50) << "lcm-logplayer played the samples";
  for (size_t i = before; i < tap.marg.size(); ++i) {
    const auto* b = reinterpret_cast<const uint8_t*>(tap.marg[i].data());
    fresh.Verify("MOCAP/ann/l_shank/MARG", b, tap.marg[i].size(), &n);
    live.Verify("MOCAP/ann/l_shank/MARG", b, tap.marg[i].size(), &n);
  }
  // Every played sample that arrived verifies (multicast on a loaded machine may drop some of a
  // 4x playback: CI lost 46 of 220 once; they are not counted, never miscounted), and most arrive.
  const uint64_t played = tap.marg.size() - before;
  const auto& fc = fresh.counts();
  EXPECT_LE(fc.bad_mac, 1u) << "the trailers survived the log and the player (only the forged sample fails)";
  EXPECT_LE(fc.missing, 1u) << "only the stranger's unsigned sample";
  EXPECT_EQ(fc.valid + fc.replayed + fc.bad_mac + fc.missing, played);
  EXPECT_GE(fc.valid, live_valid / 2);
  EXPECT_GE(fresh.counts().replayed, 1u) << "the replayed sample is in the log too";
  EXPECT_EQ(live.counts().valid, live_valid) << "nothing of the playback is new to a receiver that saw it";
  EXPECT_GT(live.counts().replayed, 50u);
}

}  // namespace
}  // namespace mocap::link
