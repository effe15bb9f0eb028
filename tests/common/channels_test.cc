#include "mocap/common/channels.h"

#include <gtest/gtest.h>

#include <regex>

namespace mocap::channels {
namespace {

TEST(Channels, NamesFollowTheConvention) {
  EXPECT_EQ(Marg("alice", Segment::kLeftForearm), "MOCAP/alice/l_forearm/MARG");
  EXPECT_EQ(Raw("bob", Segment::kPelvis), "MOCAP/bob/pelvis/RAW");
  EXPECT_EQ(SensorHealth("bob", Segment::kHead), "MOCAP/bob/head/HEALTH");
  EXPECT_EQ(Orientation("bob", Segment::kRightFoot), "MOCAP/bob/r_foot/ORIENT");
  EXPECT_EQ(Posture("w-1"), "MOCAP/w-1/POSTURE");
  EXPECT_EQ(Fix("w_2"), "MOCAP/w_2/FIX");
  EXPECT_EQ(WearerHealth("x"), "MOCAP/x/HEALTH");
  EXPECT_EQ(Command("T7/"), "T7/MOCAP/CMD");
  EXPECT_EQ(CommandAck(), "MOCAP/CMD_ACK");
  EXPECT_EQ(NodeStatus("fusiond"), "MOCAP/NODE/fusiond");
}

TEST(Channels, RegexesSelectExactlyTheirChannels) {
  // LCM anchors subscription regexes at both ends; std::regex_match does the same.
  const std::regex alice(MargRegex("alice"));
  const std::regex all(MargRegex());
  const std::regex postures(PostureRegex());
  EXPECT_TRUE(std::regex_match(Marg("alice", Segment::kChest), alice));
  EXPECT_FALSE(std::regex_match(Marg("alice2", Segment::kChest), alice));
  EXPECT_FALSE(std::regex_match(Raw("alice", Segment::kChest), alice));
  EXPECT_TRUE(std::regex_match(Marg("bob", Segment::kRightHand), all));
  EXPECT_FALSE(std::regex_match(Posture("bob"), all));
  EXPECT_TRUE(std::regex_match(Posture("bob"), postures));
  EXPECT_FALSE(std::regex_match(WearerHealth("bob"), postures));
  const std::regex pre(MargRegex("", "T.1/"));  // a prefix with regex characters is escaped
  EXPECT_TRUE(std::regex_match(Marg("a", Segment::kHead, "T.1/"), pre));
  EXPECT_FALSE(std::regex_match(Marg("a", Segment::kHead, "TX1/"), pre));
}

TEST(Channels, ParseRoundTripsEverySegment) {
  for (int i = 0; i < kNumSegments; ++i) {
    const Segment s = *SegmentFromIndex(i);
    SegmentChannel out;
    ASSERT_TRUE(ParseSegmentChannel(Marg("carol", s), &out));
    EXPECT_EQ(out.wearer, "carol");
    EXPECT_EQ(out.segment, s);
    EXPECT_EQ(out.kind, "MARG");
    EXPECT_EQ(SegmentFromName(SegmentName(s)), s);
  }
  SegmentChannel out;
  EXPECT_FALSE(ParseSegmentChannel("MOCAP/carol/tail/MARG", &out));
  EXPECT_FALSE(ParseSegmentChannel("MOCAP/ca rol/head/MARG", &out));
  EXPECT_FALSE(ParseSegmentChannel("MOCAP/carol/head/FOO", &out));
  EXPECT_FALSE(ParseSegmentChannel("OTHER/carol/head/MARG", &out));
  EXPECT_TRUE(ParseSegmentChannel("P/MOCAP/carol/head/RAW", &out, "P/"));
}

TEST(Channels, WearerNames) {
  EXPECT_TRUE(IsValidWearerName("Alice_01-b"));
  EXPECT_FALSE(IsValidWearerName(""));
  EXPECT_FALSE(IsValidWearerName("a/b"));
  EXPECT_FALSE(IsValidWearerName(std::string(33, 'a')));
}

}  // namespace
}  // namespace mocap::channels
