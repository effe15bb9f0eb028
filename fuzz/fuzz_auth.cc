// What a stranger can put on an authenticated LCM group or an MQTT topic (link/auth.h,
// link/topics.h): a message checked by the Verifier (never valid without the key; a valid one
// replayed is refused), a topic parsed by the base bridge's rules, a key file's text.
#include <stdexcept>

#include "fuzz_support.h"
#include "mocap/link/auth.h"
#include "mocap/link/topics.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mocap::link;
  SiteKey key;
  key.bytes.fill(7);
  static Verifier v(key, 1024);  // across inputs: the sender table stays bounded
  SiteKey key_b = key;
  key_b.mac = Mac::kBlake2b;
  static Verifier vb(key_b, 1024);
  size_t n = 0;
  if (v.Verify("MOCAP/ann/POSTURE", data, size, &n) == Verdict::kValid) mocap::fuzz::Finding("a forged message verified");
  if (vb.Verify("MOCAP/ann/POSTURE", data, size, &n) == Verdict::kValid) mocap::fuzz::Finding("a forged message verified (blake2b)");
  if (v.senders() > 1024 || vb.senders() > 1024) mocap::fuzz::Finding("the sender table grew past its bound");
  // A valid message made of the input, then its replay.
  Signer s(key, 42, 1000000 + size);
  const std::string m = s.Sign("MOCAP/CMD", std::string_view(reinterpret_cast<const char*>(data), size));
  Verifier fresh(key);
  if (fresh.Verify("MOCAP/CMD", reinterpret_cast<const uint8_t*>(m.data()), m.size(), &n) != Verdict::kValid || n != size)
    mocap::fuzz::Finding("a signed message did not verify");
  if (fresh.Verify("MOCAP/CMD", reinterpret_cast<const uint8_t*>(m.data()), m.size(), &n) != Verdict::kReplayed)
    mocap::fuzz::Finding("a replay verified");
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (const auto t = ParseTopic("site", text)) {
    if (t->wearer.empty() || t->channel.empty()) mocap::fuzz::Finding("a topic parsed with an empty part");
    (void)MayComeFrom(t->channel, t->wearer);
  }
  (void)ClassOf(text);
  try {
    (void)ParseSiteKey(text);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
