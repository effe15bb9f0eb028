#pragma once
// LCM message authentication with a site key (pure: no I/O, no clock; the caller gives the
// counter's start).
//
// An authenticated message is the LCM payload followed by a trailer:
//   magic           4 bytes: "MCS1" (SipHash-2-4-128) or "MCA1" (BLAKE2b-256), the site's MAC
//   sender id       8 bytes, big-endian: who signed (a stable id per process role, SenderId())
//   counter         8 bytes, big-endian: strictly increasing per sender
//   MAC             16 bytes (siphash) or 32 (blake2b), under a key derived from the site key:
//     siphash: libsodium's crypto_shorthash_siphashx24 (SipHash-2-4, 128-bit output) under
//              BLAKE2b("mocap-auth-v2 siphash-2-4-128", key = site key)[0..16) over
//              channel 0x00 payload sender id counter                       (36-byte trailer)
//     blake2b: libsodium's crypto_generichash (keyed BLAKE2b-256) under the site key over
//              "mocap-auth-v1" 0x00 channel 0x00 payload sender id counter  (52-byte trailer)
// The site chooses one in its key file ("siphash <hex>" or "blake2b <hex>"; digits alone:
// siphash); a receiver accepts only its own, so there is nothing to downgrade to. SipHash is
// the default because it is a PRF built for short messages (Aumasson & Bernstein, "SipHash: a
// fast short-input PRF", INDOCRYPT 2012, which proposes it as a MAC) and a 130-byte MARG sample
// costs a third of BLAKE2b's (link/README.md has the figures).
// lcm-gen's decoders read the payload and ignore what follows it, so stock LCM tools
// (lcm-logger, lcm-logplayer, lcm-spy, Python) still decode authenticated traffic; a receiver
// with the key verifies and strips the trailer. The MAC covers the channel, so a message cannot be
// moved to another channel (another wearer's, the command channel) and stay valid.
//
// Replay: a receiver keeps per sender the highest counter it accepted and a 64-message window
// below it (reordering on one network); a counter at or below a seen one, or older than the
// window, is a replay. Only messages with a valid MAC create or update a sender's entry, so a
// stranger without the key cannot fill the table; it is bounded (max_senders) all the same, and a
// new sender beyond it is refused and counted.
// A sender's counter starts at the caller's choice: the wall clock in microseconds at its start
// (then +1 per message) keeps it increasing across restarts of the same role.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <memory>
#include <unordered_map>
#include <vector>

namespace mocap::link {

/// The site's MAC (see the top of this file).
enum class Mac { kSipHash, kBlake2b };
const char* MacName(Mac m);
/// Bytes of the MAC itself, and of the whole trailer (magic, sender id, counter, MAC).
size_t MacSize(Mac m);
size_t TrailerSize(Mac m);
/// The trailer's 4-byte magic.
const char* TrailerMagic(Mac m);

struct SiteKey {
  std::array<uint8_t, 32> bytes{};
  Mac mac = Mac::kSipHash;
};

/// The key from its text form: an optional MAC name ("siphash" or "blake2b", then spaces or a
/// ':') and 64 hexadecimal digits (leading and trailing spaces and newlines allowed).
/// Throws std::invalid_argument saying what is wrong (never the key's digits).
SiteKey ParseSiteKey(std::string_view text);

namespace detail {
/// A key prepared for one MAC (the sub-key or the keyed state derived once per process).
class MacKey {
 public:
  explicit MacKey(const SiteKey& key);
  ~MacKey();
  MacKey(const MacKey&) = delete;
  MacKey& operator=(const MacKey&) = delete;
  Mac mac() const { return mac_; }
  /// The MAC of channel, payload and the 16 bytes of sender id and counter (`ids`) into `out`.
  void Compute(std::string_view channel, const uint8_t* payload, size_t n, const uint8_t* ids, uint8_t* out);

 private:
  Mac mac_;
  alignas(64) unsigned char state_[512];  // siphash: the 16-byte sub-key; blake2b: the keyed state
  std::vector<uint8_t> scratch_;          // siphash's one-shot input beyond 512 bytes (shorter: on the stack)
};
}  // namespace detail

/// A stable 64-bit sender id for a process role ("sensord/ann/l_foot", "fusiond/base").
uint64_t SenderId(std::string_view role);

class Signer {
 public:
  Signer(const SiteKey& key, uint64_t sender_id, uint64_t first_counter);
  ~Signer();
  Signer(const Signer&) = delete;
  Signer& operator=(const Signer&) = delete;
  /// `payload` followed by its trailer (the next counter).
  std::string Sign(std::string_view channel, std::string_view payload);
  uint64_t sender_id() const { return sender_; }
  uint64_t next_counter() const { return counter_; }
  Mac mac() const { return key_.mac(); }

 private:
  detail::MacKey key_;
  uint64_t sender_, counter_;
};

enum class Verdict { kValid, kMissing, kBadMac, kReplayed, kTooManySenders };
const char* VerdictName(Verdict v);

class Verifier {
 public:
  explicit Verifier(const SiteKey& key, size_t max_senders = 65536);
  ~Verifier();
  Verifier(const Verifier&) = delete;
  Verifier& operator=(const Verifier&) = delete;
  /// Checks `message` (payload + trailer) received on `channel`. kValid: *payload_size is the
  /// payload's length (the trailer stripped) and the sender's window moved. Anything else: the
  /// message is to be dropped; the matching counter went up.
  Verdict Verify(std::string_view channel, const uint8_t* message, size_t size, size_t* payload_size,
                 uint64_t* sender = nullptr);

  struct Counts {
    uint64_t valid = 0, missing = 0, bad_mac = 0, replayed = 0, too_many_senders = 0;
  };
  const Counts& counts() const { return counts_; }
  size_t senders() const { return window_.size(); }
  Mac mac() const { return key_.mac(); }

 private:
  struct Window {
    uint64_t highest = 0;
    uint64_t seen = 0;  // bit i: highest - i was accepted
  };
  detail::MacKey key_;
  size_t max_senders_;
  std::unordered_map<uint64_t, Window> window_;
  Counts counts_;
};

}  // namespace mocap::link

namespace mocap::link {

/// A process's side of the authentication: with a key, every message it publishes gets a
/// trailer (Wrap) and every message it receives must carry a valid one (Unwrap); without a key
/// both pass messages through unchanged (the lab's mode).
class MessageAuth {
 public:
  MessageAuth() = default;
  MessageAuth(const SiteKey& key, std::string_view role, uint64_t first_counter)
      : signer_(std::make_unique<Signer>(key, SenderId(role), first_counter)), verifier_(std::make_unique<Verifier>(key)) {}
  bool enabled() const { return signer_ != nullptr; }
  /// The bytes to publish on `channel`.
  std::string Wrap(std::string_view channel, std::string_view payload) {
    return signer_ ? signer_->Sign(channel, payload) : std::string(payload);
  }
  /// An lcm-gen message encoded for `channel`, signed when there is a key.
  template <class Msg>
  std::string Encode(std::string_view channel, const Msg& m) {
    std::string bytes(static_cast<size_t>(m.getEncodedSize()), '\0');
    m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    return signer_ ? signer_->Sign(channel, bytes) : bytes;
  }
  /// True when the message may be used; *payload_size is then its LCM payload's length. False:
  /// dropped (counted in counts()).
  bool Unwrap(std::string_view channel, const uint8_t* data, size_t size, size_t* payload_size) {
    if (!verifier_) {
      *payload_size = size;
      return true;
    }
    last_ = verifier_->Verify(channel, data, size, payload_size);
    return last_ == Verdict::kValid;
  }
  Verdict last_verdict() const { return last_; }
  Verifier::Counts counts() const { return verifier_ ? verifier_->counts() : Verifier::Counts{}; }
  /// Messages refused: missing, bad MAC, replayed, beyond the sender bound.
  uint64_t refused() const {
    const auto c = counts();
    return c.missing + c.bad_mac + c.replayed + c.too_many_senders;
  }

 private:
  std::unique_ptr<Signer> signer_;
  std::unique_ptr<Verifier> verifier_;
  Verdict last_ = Verdict::kValid;
};

}  // namespace mocap::link
