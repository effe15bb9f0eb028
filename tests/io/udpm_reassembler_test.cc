// LCM's UDP multicast protocol under hostile datagrams: what a stranger on the group can make a
// receiver hold (memory, time) and whether the counters say exactly what happened.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "mocap/io/udpm_receiver.h"

namespace mocap::io {
namespace {

void Put32(std::vector<uint8_t>& b, uint32_t v) {
  for (int k = 3; k >= 0; --k) b.push_back(static_cast<uint8_t>(v >> (8 * k)));
}
void Put16(std::vector<uint8_t>& b, uint16_t v) {
  b.push_back(static_cast<uint8_t>(v >> 8));
  b.push_back(static_cast<uint8_t>(v));
}
std::vector<uint8_t> Short(const std::string& channel, const std::string& payload, uint32_t seq = 1) {
  std::vector<uint8_t> b;
  Put32(b, 0x4c433032);
  Put32(b, seq);
  b.insert(b.end(), channel.begin(), channel.end());
  b.push_back(0);
  b.insert(b.end(), payload.begin(), payload.end());
  return b;
}
// One fragment as LCM sends it: fragment 0 carries the channel before its data.
std::vector<uint8_t> Fragment(uint32_t seq, uint32_t size, uint32_t offset, uint16_t frag, uint16_t count,
                              const std::string& channel, const std::vector<uint8_t>& data) {
  std::vector<uint8_t> b;
  Put32(b, 0x4c433033);
  Put32(b, seq);
  Put32(b, size);
  Put32(b, offset);
  Put16(b, frag);
  Put16(b, count);
  if (frag == 0) {
    b.insert(b.end(), channel.begin(), channel.end());
    b.push_back(0);
  }
  b.insert(b.end(), data.begin(), data.end());
  return b;
}
// A whole message cut into fragments of `piece` bytes.
std::vector<std::vector<uint8_t>> Fragments(uint32_t seq, const std::string& channel, const std::vector<uint8_t>& msg,
                                            size_t piece) {
  std::vector<std::vector<uint8_t>> out;
  const uint16_t count = static_cast<uint16_t>((msg.size() + piece - 1) / piece);
  for (uint16_t f = 0; f < count; ++f) {
    const size_t at = f * piece, n = std::min(piece, msg.size() - at);
    out.push_back(Fragment(seq, static_cast<uint32_t>(msg.size()), static_cast<uint32_t>(at), f, count, channel,
                           std::vector<uint8_t>(msg.begin() + static_cast<long>(at), msg.begin() + static_cast<long>(at + n))));
  }
  return out;
}

struct Got {
  std::vector<std::pair<std::string, std::vector<uint8_t>>> messages;
  UdpmReassembler::Handler handler() {
    return [this](const std::string& ch, const uint8_t* d, int n) { messages.emplace_back(ch, std::vector<uint8_t>(d, d + n)); };
  }
};

void Feed(UdpmReassembler& rx, const std::vector<uint8_t>& d, uint64_t source, int64_t now, Got& got) {
  rx.Feed(d.data(), d.size(), source, now, got.handler());
}

TEST(UdpmReassembler, ShortMessagesAndTheChannelRule) {
  UdpmReassembler rx;
  Got got;
  Feed(rx, Short("MOCAP/ann/POSTURE", "abc"), 1, 0, got);
  Feed(rx, Short(std::string(63, 'c'), ""), 1, 0, got);         // 63: LCM's longest
  Feed(rx, Short(std::string(64, 'c'), "x"), 1, 0, got);        // 64: LCM never sends it
  Feed(rx, Short(std::string("A\x01" "B", 3), "x"), 1, 0, got);  // unprintable
  Feed(rx, Short("", "x"), 1, 0, got);                          // empty
  std::vector<uint8_t> no_nul = {0x4c, 0x43, 0x30, 0x32, 0, 0, 0, 1, 'A', 'B'};
  Feed(rx, no_nul, 1, 0, got);
  Feed(rx, {1, 2, 3}, 1, 0, got);
  ASSERT_EQ(got.messages.size(), 2u);
  EXPECT_EQ(got.messages[0].first, "MOCAP/ann/POSTURE");
  EXPECT_EQ(std::string(got.messages[0].second.begin(), got.messages[0].second.end()), "abc");
  EXPECT_EQ(rx.counters().datagrams, 7);
  EXPECT_EQ(rx.counters().messages, 2);
  EXPECT_EQ(rx.counters().malformed, 5);
}

TEST(UdpmReassembler, FragmentedMessageInAnyOrderWithDuplicates) {
  UdpmReassembler rx;
  Got got;
  std::vector<uint8_t> msg(200000);
  for (size_t i = 0; i < msg.size(); ++i) msg[i] = static_cast<uint8_t>(i * 7 + 3);
  auto f = Fragments(9, "BIG", msg, 60000);  // 4 fragments
  ASSERT_EQ(f.size(), 4u);
  Feed(rx, f[2], 5, 0, got);
  Feed(rx, f[2], 5, 0, got);  // a duplicate
  Feed(rx, f[0], 5, 0, got);
  Feed(rx, f[3], 5, 0, got);
  EXPECT_TRUE(got.messages.empty());
  EXPECT_EQ(rx.partial_bytes(), 200000u - 60000u);  // only what arrived is held
  Feed(rx, f[1], 5, 0, got);
  ASSERT_EQ(got.messages.size(), 1u);
  EXPECT_EQ(got.messages[0].first, "BIG");
  EXPECT_EQ(got.messages[0].second, msg);
  EXPECT_EQ(rx.counters().fragments_duplicate, 1);
  EXPECT_EQ(rx.counters().fragments_dropped, 0);
  EXPECT_EQ(rx.partial_bytes(), 0u);
  EXPECT_EQ(rx.partials(), 0u);
}

TEST(UdpmReassembler, AnnouncedSizesCostNothingAndHugeOnesAreMalformed) {
  UdpmReassembler rx;  // defaults: 4 MiB a message, 16 MiB held, 64 partials
  Got got;
  // The attack: 36-byte datagrams that announce 64 MiB (beyond the cap: malformed) and 4 MiB
  // (within it: held, but only their 16 bytes of data), from 1000 senders.
  for (uint32_t s = 0; s < 1000; ++s) {
    Feed(rx, Fragment(1, 64u << 20, 0, 1, 1000, "", std::vector<uint8_t>(16, 1)), s, 0, got);
    Feed(rx, Fragment(2, 4u << 20, 16, 1, 100, "", std::vector<uint8_t>(16, 1)), s + 5000, 0, got);
  }
  EXPECT_EQ(rx.counters().malformed, 1000);
  EXPECT_LE(rx.partials(), 64u);
  EXPECT_LE(rx.partial_bytes(), 64u * 16u);
  EXPECT_EQ(rx.counters().partials_evicted, 1000 - 64);
  EXPECT_EQ(rx.counters().fragments_dropped, 1000 - 64);  // one fragment each: what arrived, not what was announced
  EXPECT_EQ(rx.counters().messages_incomplete, 1000 - 64);
  // A real message still gets through.
  std::vector<uint8_t> msg(100000, 42);
  for (const auto& d : Fragments(3, "REAL", msg, 60000)) Feed(rx, d, 99999, 0, got);
  ASSERT_EQ(got.messages.size(), 1u);
  EXPECT_EQ(got.messages[0].second, msg);
}

TEST(UdpmReassembler, HeldBytesStayWithinTheBudget) {
  UdpmLimits lim;
  lim.max_message_bytes = 1 << 20;
  lim.max_partial_bytes = 1 << 20;
  UdpmReassembler rx(lim);
  Got got;
  int64_t sent = 0;
  for (uint32_t s = 0; s < 100; ++s) {  // 100 senders, each 5 of 10 fragments of a 600 kB message
    for (uint16_t f = 0; f < 5; ++f, ++sent)
      Feed(rx, Fragment(1, 600000, f * 60000u, f, 10, "X", std::vector<uint8_t>(60000, 7)), s, 0, got);
    ASSERT_LE(rx.partial_bytes(), lim.max_partial_bytes);
  }
  EXPECT_TRUE(got.messages.empty());
  // Every fragment is either held or counted as dropped.
  EXPECT_EQ(rx.counters().fragments_dropped + static_cast<int64_t>(rx.partial_bytes() / 60000), sent);
  EXPECT_GT(rx.counters().partials_evicted, 90);
}

TEST(UdpmReassembler, IncompleteMessagesTimeOutAndContradictionsAreDropped) {
  UdpmReassembler rx;
  Got got;
  std::vector<uint8_t> msg(130000, 1);
  auto f = Fragments(1, "A", msg, 60000);  // 3 fragments
  Feed(rx, f[0], 1, 0, got);
  rx.Expire(500000);
  EXPECT_EQ(rx.partials(), 1u);
  rx.Expire(1500000);  // older than 1 s
  EXPECT_EQ(rx.partials(), 0u);
  EXPECT_EQ(rx.counters().fragments_dropped, 1);
  // A fragment that says another size for the same message: the old one is given up.
  Feed(rx, f[0], 1, 2000000, got);
  Feed(rx, Fragment(1, 140000, 60000, 1, 3, "", std::vector<uint8_t>(60000, 1)), 1, 2000000, got);
  EXPECT_EQ(rx.counters().fragments_dropped, 2);
  // Fragments that do not tile the message (overlapping offsets) are malformed, not delivered.
  Feed(rx, Fragment(5, 120000, 0, 0, 2, "B", std::vector<uint8_t>(60000, 1)), 7, 2000000, got);
  Feed(rx, Fragment(5, 120000, 59000, 1, 2, "", std::vector<uint8_t>(61000, 1)), 7, 2000000, got);
  EXPECT_TRUE(got.messages.empty());
  // Zero sizes, empty fragments, a fragment past the end, count 1 or 0, frag >= count.
  const int64_t before = rx.counters().malformed;
  Feed(rx, Fragment(6, 0, 0, 0, 2, "C", {}), 8, 0, got);
  Feed(rx, Fragment(6, 10, 0, 1, 2, "", {}), 8, 0, got);
  Feed(rx, Fragment(6, 10, 8, 1, 2, "", std::vector<uint8_t>(5, 1)), 8, 0, got);
  Feed(rx, Fragment(6, 10, 0, 0, 1, "C", std::vector<uint8_t>(5, 1)), 8, 0, got);
  Feed(rx, Fragment(6, 10, 0, 0, 0, "C", std::vector<uint8_t>(5, 1)), 8, 0, got);
  Feed(rx, Fragment(6, 10, 0, 2, 2, "", std::vector<uint8_t>(5, 1)), 8, 0, got);
  Feed(rx, Fragment(6, 10, 0, 0, 2, std::string(70, 'x'), std::vector<uint8_t>(5, 1)), 8, 0, got);
  EXPECT_EQ(rx.counters().malformed - before, 7);
  EXPECT_TRUE(got.messages.empty());
}

}  // namespace
}  // namespace mocap::io
