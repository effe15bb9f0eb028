// The site key's message authentication: valid, tampered (payload, channel, trailer), replayed,
// reordered within the window, too old, wrong key, missing trailer, the sender table's bound;
// the key's text form; and an authenticated message still decodes with lcm-gen's decoder.
#include "mocap/link/auth.h"

#include <gtest/gtest.h>

#include <vector>

#include "mocap/body_posture_t.hpp"
#include "mocap/common/lcm_decode.h"

namespace mocap::link {
namespace {

SiteKey Key(uint8_t seed, Mac mac = Mac::kSipHash) {
  SiteKey k;
  for (size_t i = 0; i < k.bytes.size(); ++i) k.bytes[i] = static_cast<uint8_t>(seed + 7 * i);
  k.mac = mac;
  return k;
}

}  // namespace
void PrintTo(Mac m, std::ostream* os) { *os << MacName(m); }
namespace {

// Every behaviour, for each of the site's MACs.
class AuthMac : public testing::TestWithParam<Mac> {
 protected:
  static SiteKey Key(uint8_t seed) { return link::Key(seed, GetParam()); }
  static size_t kTrailerSize() { return TrailerSize(GetParam()); }
};

Verdict Check(Verifier& v, const std::string& ch, const std::string& m, size_t* n = nullptr) {
  size_t len = 0;
  const Verdict r = v.Verify(ch, reinterpret_cast<const uint8_t*>(m.data()), m.size(), &len);
  if (n) *n = len;
  return r;
}

TEST_P(AuthMac, ValidMessagesPassWithTheirPayload) {
  Signer s(Key(1), SenderId("sensord/ann/l_foot"), 1000);
  Verifier v(Key(1));
  const std::string payload = "hello posture";
  const std::string m = s.Sign("MOCAP/ann/l_foot/MARG", payload);
  EXPECT_EQ(m.size(), payload.size() + kTrailerSize());
  size_t n = 0;
  EXPECT_EQ(Check(v, "MOCAP/ann/l_foot/MARG", m, &n), Verdict::kValid);
  EXPECT_EQ(n, payload.size());
  EXPECT_EQ(m.substr(0, n), payload);
  EXPECT_EQ(s.next_counter(), 1001u);
  EXPECT_EQ(v.counts().valid, 1u);
}

TEST_P(AuthMac, TamperingAnyPartFailsTheMac) {
  Signer s(Key(1), 42, 5);
  Verifier v(Key(1));
  const std::string m = s.Sign("MOCAP/CMD", "capture");
  for (size_t i = 0; i < m.size(); ++i) {
    if (i >= m.size() - kTrailerSize() && i < m.size() - kTrailerSize() + 4) continue;  // the magic: "missing"
    std::string t = m;
    t[i] = static_cast<char>(t[i] ^ 0x01);
    EXPECT_EQ(Check(v, "MOCAP/CMD", t), Verdict::kBadMac) << "byte " << i;
  }
  // Moved to another channel: the MAC covers the channel.
  EXPECT_EQ(Check(v, "MOCAP/bob/POSTURE", m), Verdict::kBadMac);
  // Another key.
  Verifier other(Key(2));
  EXPECT_EQ(Check(other, "MOCAP/CMD", m), Verdict::kBadMac);
  EXPECT_EQ(v.counts().bad_mac, m.size() - 4 + 1);
  EXPECT_EQ(v.counts().valid, 0u);
  EXPECT_EQ(v.senders(), 0u);  // failures never create a sender
  EXPECT_EQ(Check(v, "MOCAP/CMD", m), Verdict::kValid);
}

TEST_P(AuthMac, ReplaysAndOldCountersAreRefusedReorderingIsNot) {
  Signer s(Key(3), 7, 100);
  Verifier v(Key(3));
  std::vector<std::string> m;
  for (int i = 0; i < 100; ++i) m.push_back(s.Sign("C", "x" + std::to_string(i)));
  EXPECT_EQ(Check(v, "C", m[10]), Verdict::kValid);
  EXPECT_EQ(Check(v, "C", m[10]), Verdict::kReplayed);
  EXPECT_EQ(Check(v, "C", m[12]), Verdict::kValid);
  EXPECT_EQ(Check(v, "C", m[11]), Verdict::kValid);  // late, within the window
  EXPECT_EQ(Check(v, "C", m[11]), Verdict::kReplayed);
  EXPECT_EQ(Check(v, "C", m[90]), Verdict::kValid);
  EXPECT_EQ(Check(v, "C", m[27]), Verdict::kValid);   // 63 behind: still inside
  EXPECT_EQ(Check(v, "C", m[26]), Verdict::kReplayed);  // 64 behind: too old
  EXPECT_EQ(Check(v, "C", m[12]), Verdict::kReplayed);
  EXPECT_EQ(v.counts().replayed, 4u);
  // A restart of the same role with a later counter goes on; one with an earlier counter is refused.
  Signer again(Key(3), 7, 10000);
  EXPECT_EQ(Check(v, "C", again.Sign("C", "after restart")), Verdict::kValid);
  Signer back(Key(3), 7, 50);
  EXPECT_EQ(Check(v, "C", back.Sign("C", "clock went back")), Verdict::kReplayed);
}

TEST_P(AuthMac, MissingTrailerAndTheSenderBound) {
  Verifier v(Key(4), 3);
  EXPECT_EQ(Check(v, "C", "plain LCM message without a trailer, long enough to hold one..........."), Verdict::kMissing);
  EXPECT_EQ(Check(v, "C", "short"), Verdict::kMissing);
  EXPECT_EQ(Check(v, "C", ""), Verdict::kMissing);
  for (uint64_t id = 1; id <= 3; ++id) EXPECT_EQ(Check(v, "C", Signer(Key(4), id, 1).Sign("C", "p")), Verdict::kValid);
  EXPECT_EQ(Check(v, "C", Signer(Key(4), 4, 1).Sign("C", "p")), Verdict::kTooManySenders);
  EXPECT_EQ(Check(v, "C", Signer(Key(4), 2, 2).Sign("C", "p")), Verdict::kValid);  // known senders go on
  EXPECT_EQ(v.counts().missing, 3u);
  EXPECT_EQ(v.counts().too_many_senders, 1u);
  EXPECT_EQ(v.senders(), 3u);
}

INSTANTIATE_TEST_SUITE_P(Macs, AuthMac, testing::Values(Mac::kSipHash, Mac::kBlake2b),
                         [](const testing::TestParamInfo<Mac>& i) { return std::string(MacName(i.param)); });

TEST(Auth, TheTwoMacsHaveTheirTrailersAndRefuseEachOther) {
  EXPECT_EQ(TrailerSize(Mac::kSipHash), 36u);
  EXPECT_EQ(TrailerSize(Mac::kBlake2b), 52u);
  Signer sip(Key(1, Mac::kSipHash), 9, 1), blake(Key(1, Mac::kBlake2b), 9, 1);
  const std::string a = sip.Sign("MOCAP/CMD", "capture"), b = blake.Sign("MOCAP/CMD", "capture");
  EXPECT_EQ(a.substr(a.size() - 36, 4), "MCS1");
  EXPECT_EQ(b.substr(b.size() - 52, 4), "MCA1");
  // The same key under the other MAC: a receiver takes only its site's MAC (nothing to downgrade to).
  Verifier vsip(Key(1, Mac::kSipHash)), vblake(Key(1, Mac::kBlake2b));
  EXPECT_EQ(Check(vsip, "MOCAP/CMD", b), Verdict::kMissing);
  EXPECT_EQ(Check(vblake, "MOCAP/CMD", a), Verdict::kMissing);
  // A siphash trailer relabelled as blake2b's (and padded to its length) fails the MAC.
  std::string relabelled = a;
  relabelled.replace(a.size() - 36, 4, "MCA1");
  relabelled += std::string(16, '\0');
  EXPECT_EQ(Check(vblake, "MOCAP/CMD", relabelled), Verdict::kBadMac);
  EXPECT_EQ(Check(vsip, "MOCAP/CMD", a), Verdict::kValid);
  EXPECT_EQ(Check(vblake, "MOCAP/CMD", b), Verdict::kValid);
}

TEST(Auth, KeyTextAndSenderIds) {
  const std::string hex = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF";
  const SiteKey k = ParseSiteKey(hex + "\n");
  EXPECT_EQ(k.bytes[0], 0x00);
  EXPECT_EQ(k.bytes[1], 0x11);
  EXPECT_EQ(k.bytes[31], 0xff);
  EXPECT_EQ(k.mac, Mac::kSipHash);  // digits alone: the default MAC
  EXPECT_EQ(ParseSiteKey("blake2b " + hex).mac, Mac::kBlake2b);
  EXPECT_EQ(ParseSiteKey("  blake2b:" + hex + "\n").mac, Mac::kBlake2b);
  EXPECT_EQ(ParseSiteKey("siphash\t" + hex).mac, Mac::kSipHash);
  EXPECT_EQ(ParseSiteKey("blake2b " + hex).bytes, k.bytes);
  EXPECT_THROW(ParseSiteKey("md5 " + hex), std::invalid_argument);
  EXPECT_THROW(ParseSiteKey("blake2b"), std::invalid_argument);
  try {
    ParseSiteKey(hex.substr(0, 20) + " " + hex.substr(20));  // a space inside the digits
    ADD_FAILURE() << "a key with a space inside parsed";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).find("00112233"), std::string::npos) << "the message must not echo the key";
  }
  EXPECT_THROW(ParseSiteKey(hex.substr(1)), std::invalid_argument);
  EXPECT_THROW(ParseSiteKey("zz" + hex.substr(2)), std::invalid_argument);
  EXPECT_THROW(ParseSiteKey(""), std::invalid_argument);
  try {
    ParseSiteKey("g" + hex.substr(1));
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).find("1122"), std::string::npos) << "the message must not echo the key";
  }
  EXPECT_EQ(SenderId("sensord/ann/l_foot"), SenderId("sensord/ann/l_foot"));
  EXPECT_NE(SenderId("sensord/ann/l_foot"), SenderId("sensord/ann/r_foot"));
}

TEST(Auth, LcmGenDecodersReadAnAuthenticatedMessage) {
  body_posture_t p{};
  p.utime = 123456;
  p.wearer = "ann";
  p.seq = 9;
  std::string bytes(static_cast<size_t>(p.getEncodedSize()), '\0');
  p.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  Signer s(Key(5), 1, 1);
  const std::string m = s.Sign("MOCAP/ann/POSTURE", bytes);
  body_posture_t q;
  ASSERT_TRUE(DecodeLcm(&q, m.data(), m.size()));  // the trailer after the payload is ignored
  EXPECT_EQ(q.utime, 123456);
  EXPECT_EQ(q.wearer, "ann");
  EXPECT_EQ(q.seq, 9);
}

}  // namespace
}  // namespace mocap::link
