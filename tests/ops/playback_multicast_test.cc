// Live playback: a recorded session played by lcm-logplayer over real multicast (in the private
// namespace ctest runs this in) into a live mocap-fusiond gives the postures of the offline replay.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "lcm_conversions.h"
#include "mocap/body_posture_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/io/netns.h"
#include "mocap/ops/replay.h"
#include "mocap/ops/sim_session.h"
#include "mocap/ops/supervisor.h"
#include "support/process.h"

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
  std::vector<fusion::PostureFrame> live;
  struct Rx {
    std::mutex* mu;
    std::vector<fusion::PostureFrame>* out;
    void Handle(const lcm::ReceiveBuffer* rb, const std::string&) {
      body_posture_t p;
      if (!DecodeLcm(&p, rb->data, rb->data_size)) return;
      std::lock_guard<std::mutex> l(*mu);
      out->push_back(fusion::ToPostureFrame(p));
    }
  } rx{&mu, &live};
  lcm.subscribe(channels::Posture("ann"), &Rx::Handle, &rx)->setQueueCapacity(10000);
  std::atomic<bool> done{false};
  std::thread th([&] {
    while (!done) lcm.handleTimeout(50);
  });
  const test::Proc fus = test::Spawn(MOCAP_FUSIOND_BIN, {"--lcm-url", url, "--duration", "9"}, dir + "/fusiond.err");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  std::string out;
  // Played at the recorded pace (6 s): the live system sees the session as it happened.
  ASSERT_EQ(ops::RunCapture({"lcm-logplayer", "-l", url, log}, &out, 30), 0) << out;
  EXPECT_EQ(test::Wait(fus, 20), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  done = true;
  th.join();
  const std::string err = test::Slurp(dir + "/fusiond.err");
  EXPECT_NE(err.find("stopped: 9000 samples, 0 lost"), std::string::npos) << err;

  // The offline replay of the same log.
  const ops::ReplayResult off = ops::Replay(log, ops::ReplayOptions{});
  const auto& ref = off.frames.at("ann");
  ASSERT_GT(live.size(), 500u);
  std::map<int64_t, const fusion::PostureFrame*> by_time;
  for (const auto& f : ref) by_time[f.utime] = &f;
  // Posture by posture at the same newest-sample time, once captured (t > 2 s): the same filters
  // on the same samples. The postures may differ in which sample of a segment they hold (the live
  // node publishes when a set is complete by its clock, the replay by the log's): at most one
  // 10 ms sample of motion; the median is that of identical sets.
  std::vector<double> err_deg;
  for (const auto& f : live) {
    if (f.utime < so.epoch_utime + 2000000) continue;
    const auto it = by_time.find(f.utime);
    if (it == by_time.end()) continue;
    for (int i = 0; i < kNumSegments; ++i) err_deg.push_back(AngleBetween(f.q_WS[i], it->second->q_WS[i]) * 180 / M_PI);
  }
  ASSERT_GT(err_deg.size(), 300u * kNumSegments);
  std::sort(err_deg.begin(), err_deg.end());
  EXPECT_LT(err_deg[err_deg.size() / 2], 0.01);
  EXPECT_LT(err_deg[err_deg.size() * 95 / 100], 1.0);
  std::printf("live vs offline: %zu segment postures, median %.4f deg, p95 %.3f deg, max %.3f deg\n", err_deg.size(),
              err_deg[err_deg.size() / 2], err_deg[err_deg.size() * 95 / 100], err_deg.back());
  ops::RunCapture({"rm", "-rf", dir}, &out);
}
