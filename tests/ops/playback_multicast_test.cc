// Multicast tests of the fusion side (run by ctest in a private namespace). Live playback: a recorded session played by lcm-logplayer over real multicast (in the private
// namespace ctest runs this in) into a live mocap-fusiond gives the postures of the offline replay.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "mocap/body_posture_t.hpp"
#include "mocap/segment_orientation_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/netns.h"
#include "mocap/ops/replay.h"
#include "mocap/ops/sim_session.h"
#include "mocap/ops/supervisor.h"
#include "mocap/render/scene.h"
#include "support/process.h"
#include "mocap/io/udpm_receiver.h"

using namespace mocap;

TEST(Playback, LcmLogplayerIntoLiveFusionGivesTheOfflinePostures) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "needs the private network namespace (ctest runs it in one)";
  char tmpl[] = "/tmp/mocap_playback_test_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string log = dir + "/session.lcmlog";
  ops::SimSessionOptions so;
  so.duration = 6;
  ops::SimSession::WriteLog(so, log);

  const std::string url = "udpm://239.255.76.67:7769?ttl=0&recv_buf_size=4194304";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  std::mutex mu;
  std::vector<body_posture_t> live;
  struct Rx {
    std::mutex* mu;
    std::vector<body_posture_t>* out;
    void Handle(const lcm::ReceiveBuffer* rb, const std::string&) {
      body_posture_t p;
      if (!DecodeLcm(&p, rb->data, rb->data_size)) return;
      std::lock_guard<std::mutex> l(*mu);
      out->push_back(p);
    }
  } rx{&mu, &live};
  lcm.subscribe(channels::Posture("ann"), &Rx::Handle, &rx)->setQueueCapacity(10000);
  std::atomic<bool> done{false};
  std::thread th([&] {
    while (!done) lcm.handleTimeout(50);
  });
  const test::Proc fus = test::Spawn(MOCAP_FUSIOND_BIN, {"--lcm-url", url, "--duration", "10"}, dir + "/fusiond.err");
  // Until fusiond is listening (its start-up line), then played at the recorded pace (6 s).
  ASSERT_TRUE(test::WaitForText(dir + "/fusiond.err", "wearers at", 30)) << test::Slurp(dir + "/fusiond.err");
  std::string out;
  ASSERT_EQ(ops::RunCapture({"lcm-logplayer", "-l", url, log}, &out, 30), 0) << out;
  EXPECT_EQ(test::Wait(fus, 20), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  done = true;
  th.join();
  const std::string err = test::Slurp(dir + "/fusiond.err");
  EXPECT_NE(err.find("stopped: 9000 samples, 0 lost"), std::string::npos) << err;

  // The offline replay of the same log, with every filter's output per sample (ORIENT): the live
  // postures must be those filters' outputs at each posture's instant (a posture is of one instant:
  // each segment slerped between its samples around it; a late one held at its own sample). Which
  // instants a live run poses depends on how the samples arrived; what is at an instant does not.
  ops::ReplayOptions ro;
  ro.posture_log = dir + "/offline.lcmlog";
  ro.fusion.Set("publish_orientations", "true", "test");
  ops::Replay(log, ro);
  std::array<std::map<int64_t, Quat>, kNumSegments> offline;  // segment -> sample time -> q_ws
  {
    io::LcmLogReader r(ro.posture_log);
    io::LogEvent ev;
    while (r.Next(&ev)) {
      segment_orientation_t o;
      channels::SegmentChannel sc;
      if (!channels::ParseSegmentChannel(ev.channel, &sc) || sc.kind != "ORIENT" ||
          !DecodeLcm(&o, ev.data.data(), ev.data.size()))
        continue;
      offline[static_cast<size_t>(o.segment)][o.utime] = Quat{o.q_ws[0], o.q_ws[1], o.q_ws[2], o.q_ws[3]};
    }
  }
  auto quat = [](const body_posture_t& p, int i) { return Quat{p.q_ws[i][0], p.q_ws[i][1], p.q_ws[i][2], p.q_ws[i][3]}; };
  ASSERT_GT(live.size(), 500u);
  std::vector<double> err_deg;
  for (const auto& p : live) {
    if (p.utime < so.epoch_utime + 2000000) continue;  // once captured (t > 2 s)
    for (int i = 0; i < kNumSegments; ++i) {
      const auto& m = offline[static_cast<size_t>(i)];
      const int64_t t = p.utime - p.segment_age_us[i];
      auto hi = m.lower_bound(t);
      if (hi == m.end()) continue;
      Quat expect = hi->second;
      if (hi->first != t) {
        if (hi == m.begin()) continue;
        const auto lo = std::prev(hi);
        expect = Slerp(lo->second, hi->second,
                       static_cast<double>(t - lo->first) / static_cast<double>(hi->first - lo->first));
      }
      err_deg.push_back(AngleBetween(Normalized(quat(p, i)), Normalized(expect)) * 180 / M_PI);
    }
  }
  ASSERT_GT(err_deg.size(), 300u * kNumSegments);
  std::sort(err_deg.begin(), err_deg.end());
  EXPECT_LT(err_deg.back(), 0.01);
  std::printf("live vs offline: %zu segment postures, median %.4f deg, max %.4f deg\n", err_deg.size(),
              err_deg[err_deg.size() / 2], err_deg.back());
  ops::RunCapture({"rm", "-rf", dir}, &out);
}

// fusiond's receive path against LCM's own publisher: short and fragmented messages arrive whole
// and in order; datagrams that are not LCM's are counted, never delivered.
TEST(UdpmReceiver, ReceivesWhatLcmPublishesShortAndFragmentedAndCountsGarbage) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "needs the private network namespace (ctest runs it in one)";
  const std::string url = "udpm://239.255.76.67:7771?ttl=0&recv_buf_size=4194304";
  io::UdpmAddress addr;
  ASSERT_TRUE(io::ParseUdpmUrl(url, &addr));
  EXPECT_EQ(addr.port, 7771);
  EXPECT_EQ(addr.recv_buf_size, 4194304);
  io::UdpmAddress dflt;
  ASSERT_TRUE(io::ParseUdpmUrl("udpm://", &dflt));
  EXPECT_EQ(dflt.group, "239.255.76.67");
  EXPECT_EQ(dflt.port, 7667);
  EXPECT_FALSE(io::ParseUdpmUrl("memq://", &dflt));
  EXPECT_THROW(io::ParseUdpmUrl("udpm://10.0.0.1:7667", &dflt), std::invalid_argument);
  EXPECT_THROW(io::ParseUdpmUrl("udpm://239.255.76.67:99999", &dflt), std::invalid_argument);

  io::UdpmReceiver rx(addr);
  lcm::LCM pub(url);
  ASSERT_TRUE(pub.good());
  std::vector<std::pair<std::string, std::vector<uint8_t>>> sent;
  for (int i = 0; i < 300; ++i) {
    // Sizes around LCM's short-message limit and far beyond it (fragmented: 1, 2, 3+ fragments).
    const size_t size = i % 50 == 7 ? 200000 + 13 * static_cast<size_t>(i) : i % 10 == 3 ? 1390 + static_cast<size_t>(i % 20) : static_cast<size_t>(i);
    std::vector<uint8_t> data(size);
    for (size_t k = 0; k < size; ++k) data[k] = static_cast<uint8_t>(k * 31 + static_cast<size_t>(i));
    const std::string ch = "T/CH" + std::to_string(i % 7);
    pub.publish(ch, data.data(), static_cast<unsigned>(data.size()));
    sent.emplace_back(ch, std::move(data));
    if (i % 20 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // Garbage straight onto the group: too short, a wrong magic, a short message without a channel
  // end, fragments with an impossible count and offset.
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(7771);
  inet_pton(AF_INET, "239.255.76.67", &to.sin_addr);
  const std::vector<std::vector<uint8_t>> garbage = {
      {1, 2, 3},
      {0xde, 0xad, 0xbe, 0xef, 0, 0, 0, 1, 'x', 0},
      {0x4c, 0x43, 0x30, 0x32, 0, 0, 0, 9, 'n', 'o', 'e', 'n', 'd'},
      {0x4c, 0x43, 0x30, 0x33, 0, 0, 0, 9, 0, 0, 0, 10, 0, 0, 0, 0, 0, 5, 0, 2},             // fragment 5 of 2
      {0x4c, 0x43, 0x30, 0x33, 0, 0, 0, 10, 0, 0, 0, 4, 0, 0, 0, 2, 0, 1, 0, 2, 9, 9, 9, 9},  // past the end
  };
  for (const auto& g : garbage) sendto(s, g.data(), g.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  close(s);
  std::vector<std::pair<std::string, std::vector<uint8_t>>> got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (got.size() < sent.size() && std::chrono::steady_clock::now() < end) {
    pollfd p{rx.fd(), POLLIN, 0};
    if (poll(&p, 1, 50) > 0)
      rx.Drain([&](const std::string& ch, const uint8_t* d, int n) { got.emplace_back(ch, std::vector<uint8_t>(d, d + n)); });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  rx.Drain([&](const std::string& ch, const uint8_t* d, int n) { got.emplace_back(ch, std::vector<uint8_t>(d, d + n)); });
  ASSERT_EQ(got.size(), sent.size());
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(got[i].first, sent[i].first) << i;
    ASSERT_EQ(got[i].second, sent[i].second) << i << " (" << sent[i].second.size() << " bytes)";
  }
  EXPECT_EQ(rx.counters().malformed, 5);
}

// mocap-record keeps up with a flood that LCM's own receive path drops: every message, in order,
// byte for byte, fragmented ones included; SIGTERM closes a log that LCM's reader reads.
TEST(MocapRecord, RecordsAFloodLosslesslyAndStopsCleanly) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "needs the private network namespace (ctest runs it in one)";
  char tmpl[] = "/tmp/mocap_record_test_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string url = "udpm://239.255.76.67:7773?ttl=0";
  const std::string file = dir + "/rec.lcmlog";
  // Only the test's channels (the recorder's own MOCAP/NODE/record status is recorded too).
  const test::Proc rec = test::Spawn(MOCAP_RECORD_BIN, {"--lcm-url", url, "--quiet", "--prefix", "R/", file}, dir + "/rec.err");
  ASSERT_TRUE(test::WaitForText(dir + "/rec.err", "recording", 30)) << test::Slurp(dir + "/rec.err");
  lcm::LCM pub(url);
  ASSERT_TRUE(pub.good());
  std::vector<std::pair<std::string, std::vector<uint8_t>>> sent;
  for (int i = 0; i < 60000; ++i) {
    const size_t size = i % 5000 == 17 ? 150000 : 100 + static_cast<size_t>(i % 90);
    std::vector<uint8_t> data(size);
    for (size_t k = 0; k < size; ++k) data[k] = static_cast<uint8_t>(k + static_cast<size_t>(i));
    const std::string ch = "R/MOCAP/w" + std::to_string(i % 100) + "/pelvis/MARG";
    pub.publish(ch, data.data(), static_cast<unsigned>(data.size()));
    sent.emplace_back(ch, std::move(data));
    // Bursts of 500 at full speed, 2 ms apart (~250 000 messages/s): a flood LCM's own receive path
    // drops, with room for a sanitizer build's slower recorder (flat out for 60 000 messages it
    // lost 30 of them to the kernel's socket buffer once, under ASan in CI).
    if (i % 500 == 499) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  kill(rec.pid, SIGTERM);
  ASSERT_EQ(test::Wait(rec, 10), 0) << test::Slurp(dir + "/rec.err");
  io::LcmLogReader r(file);
  io::LogEvent ev;
  size_t n = 0;
  int64_t last_t = 0;
  while (r.Next(&ev)) {
    ASSERT_LT(n, sent.size());
    ASSERT_EQ(ev.channel, sent[n].first) << n;
    ASSERT_EQ(ev.data, sent[n].second) << n;
    EXPECT_GE(ev.timestamp, last_t);
    last_t = ev.timestamp;
    ++n;
  }
  EXPECT_FALSE(r.damaged()) << r.damage();
  EXPECT_EQ(n, sent.size());
  lcm::LogFile lf(file, "r");
  size_t m = 0;
  while (lf.readNextEvent()) ++m;
  EXPECT_EQ(m, sent.size());
  std::string out;
  ops::RunCapture({"rm", "-rf", dir}, &out);
}

// mocap-render live on a log played by lcm-logplayer: the postures are drawn in the wearer's
// colour (judged on their own clock), not greyed out as stale for being a week old.
TEST(MocapRenderLive, DrawsAPlayedBackLogInColour) {
  if (!io::OnlyLoopbackInterfaces()) GTEST_SKIP() << "needs the private network namespace (ctest runs it in one)";
  char tmpl[] = "/tmp/mocap_render_live_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  ops::SimSessionOptions so;
  so.duration = 4;
  ops::SimSession::WriteLog(so, dir + "/session.lcmlog");
  ops::ReplayOptions ro;
  ro.posture_log = dir + "/postures.lcmlog";
  ops::Replay(dir + "/session.lcmlog", ro);  // postures of 2026-01-01
  const std::string url = "udpm://239.255.76.67:7775?ttl=0";
  const test::Proc render = test::Spawn(MOCAP_RENDER_BIN, {"-l", url, "--duration", "3", "--png", dir + "/live.png",
                                                           "--size", "640x360", "--view", "follow"}, dir + "/render.err");
  ASSERT_TRUE(test::WaitForText(dir + "/render.err", "listening on", 30)) << test::Slurp(dir + "/render.err");
  std::string out;
  ASSERT_EQ(ops::RunCapture({"lcm-logplayer", "-l", url, "-s", "2", ro.posture_log}, &out, 30), 0) << out;
  ASSERT_EQ(test::Wait(render, 10), 0) << test::Slurp(dir + "/render.err");
  const cv::Mat img = cv::imread(dir + "/live.png");
  ASSERT_FALSE(img.empty());
  const cv::Scalar c = render::WearerColor(0);
  long coloured = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      coloured += std::abs(p[0] - c[0]) < 12 && std::abs(p[1] - c[1]) < 12 && std::abs(p[2] - c[2]) < 12;
    }
  EXPECT_GT(coloured, 200) << "the wearer is drawn grey (stale) or not at all";
  ops::RunCapture({"rm", "-rf", dir}, &out);
}
