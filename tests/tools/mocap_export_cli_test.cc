// mocap-export on a recorded log: two wearers, a corrupt posture message and a truncated tail.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <fstream>
#include <sstream>

#include "mocap/body_posture_t.hpp"
#include "mocap/body/body_model.h"
#include "mocap/io/line_reader.h"
#include "mocap/sensor/bvh.h"

namespace {

using namespace mocap;
using namespace mocap::body;

std::string Dir() {
  static std::string d = [] {
    char t[] = "/tmp/mocap_export_test_XXXXXX";
    return std::string(mkdtemp(t));
  }();
  return d;
}

TEST(MocapExport, LogToBvhAndCsvThroughDamage) {
  const std::string log = Dir() + "/postures.log";
  const BodyModel body(BodyDimensions::FromHeight(1.7));
  {
    lcm::LogFile f(log, "w");
    ASSERT_TRUE(f.good());
    for (int k = 0; k < 50; ++k)
      for (const char* w : {"alice", "bob"}) {
        SegmentArray q;
        q.fill(Quat::Identity());
        q[static_cast<int>(Segment::kLeftForearm)] = FromAxisAngle({0, 1, 0}, 0.03 * k);
        const Joints j = body.Forward(q, {0.01 * k, 0, -1});
        body_posture_t p;
        p.utime = 1000000 + 10000 * k;
        p.publish_utime = p.utime + 500;
        p.seq = k;
        p.wearer = w;
        for (int i = 0; i < kSegments; ++i) {
          p.q_ws[i][0] = q[i].w, p.q_ws[i][1] = q[i].x, p.q_ws[i][2] = q[i].y, p.q_ws[i][3] = q[i].z;
          for (int c = 0; c < 3; ++c) {
            p.p_w_inboard[i][c] = j.inboard[i][c];
            p.p_w_outboard[i][c] = j.outboard[i][c];
          }
          p.segment_state[i] = 1;
          p.segment_age_us[i] = 0;
        }
        for (int c = 0; c < 3; ++c) p.p_w_root[c] = p.root_sigma[c] = 0;
        p.root_state = 0;
        p.flags = 0;
        std::vector<uint8_t> buf(p.getEncodedSize());
        p.encode(buf.data(), 0, static_cast<int>(buf.size()));
        lcm::LogEvent ev;
        ev.eventnum = 0;
        ev.timestamp = p.utime;
        ev.channel = "MOCAP/" + std::string(w) + "/POSTURE";
        ev.datalen = static_cast<int32_t>(buf.size());
        ev.data = buf.data();
        f.writeEvent(&ev);
        if (k == 10 && std::string(w) == "bob") {  // a corrupt message
          uint8_t junk[7] = {1, 2, 3, 4, 5, 6, 7};
          ev.data = junk;
          ev.datalen = 7;
          f.writeEvent(&ev);
          // bob's posture on mallory's channel: malformed, no wearer 'mallory' or extra bob frame.
          ev.channel = "MOCAP/mallory/POSTURE";
          ev.data = buf.data();
          ev.datalen = static_cast<int32_t>(buf.size());
          f.writeEvent(&ev);
        }
      }
  }
  // Truncate the last event in half.
  ASSERT_EQ(truncate(log.c_str(), static_cast<off_t>(std::ifstream(log, std::ios::ate | std::ios::binary).tellg()) - 300), 0);
  const std::string out = Dir() + "/out.txt", bvh = Dir() + "/alice.bvh", csv = Dir() + "/all.csv";
  const int st = std::system((std::string(MOCAP_EXPORT_BIN) + " -i " + log + " --wearer alice --bvh " + bvh +
                              " --csv " + csv + " 2>" + out).c_str());
  std::ifstream e(out);
  std::stringstream msg;
  msg << e.rdbuf();
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 3) << msg.str();  // damaged: written up to the damage
  EXPECT_NE(msg.str().find("2 undecodable posture messages skipped"), std::string::npos) << msg.str();
  EXPECT_NE(msg.str().find("truncated event"), std::string::npos) << msg.str();
  const sensor::BvhClip clip = sensor::ParseBvh(io::ReadFile(bvh));
  EXPECT_EQ(clip.frames.size(), 50u);  // alice's last event is intact; bob's was cut
  EXPECT_NEAR(clip.frame_time, 0.01, 1e-9);
  const auto pose = sensor::ForwardKinematics(clip, 40, 1.0);  // metres
  const int wrist = clip.Find("LeftHand");                       // the humanoid rig's names
  SegmentArray q;
  q.fill(Quat::Identity());
  q[static_cast<int>(Segment::kLeftForearm)] = FromAxisAngle({0, 1, 0}, 0.03 * 40);
  const Joints j = body.Forward(q, {0.4, 0, -1});
  ASSERT_GE(wrist, 0);
  EXPECT_LT(Norm(pose[wrist].p_W - j.inboard[static_cast<int>(Segment::kLeftHand)]), 1e-4);
  // CSV: both wearers, one row per segment and posture.
  std::ifstream c(csv);
  long rows = 0;
  for (std::string line; std::getline(c, line);) ++rows;
  EXPECT_EQ(rows, 5 + 15 * (50 + 49));  // 4 lines stating units and frames, the header, the rows
}

}  // namespace
