#include "mocap/link/auth.h"

#include <sodium.h>

#include <cstring>
#include <stdexcept>

namespace mocap::link {
namespace {

constexpr char kDomain[] = "mocap-auth-v1";

void Be64(uint64_t v, uint8_t* out) {
  for (int i = 7; i >= 0; --i) {
    out[i] = static_cast<uint8_t>(v & 0xff);
    v >>= 8;
  }
}
uint64_t FromBe64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}

constexpr char kSipDomain[] = "mocap-auth-v2 siphash-2-4-128";
static_assert(sizeof(crypto_generichash_state) <= 512, "the keyed state's storage");
static_assert(crypto_shorthash_siphashx24_KEYBYTES <= 512 && crypto_shorthash_siphashx24_BYTES == 16, "siphash's sizes");

void Init() {
  if (sodium_init() < 0) throw std::runtime_error("libsodium cannot initialise");
}

}  // namespace

const char* MacName(Mac m) { return m == Mac::kSipHash ? "siphash" : "blake2b"; }
size_t MacSize(Mac m) { return m == Mac::kSipHash ? crypto_shorthash_siphashx24_BYTES : 32; }
size_t TrailerSize(Mac m) { return 4 + 8 + 8 + MacSize(m); }
const char* TrailerMagic(Mac m) { return m == Mac::kSipHash ? "MCS1" : "MCA1"; }

namespace detail {

MacKey::MacKey(const SiteKey& key) : mac_(key.mac) {
  Init();
  if (mac_ == Mac::kSipHash) {
    crypto_generichash(state_, crypto_shorthash_siphashx24_KEYBYTES, reinterpret_cast<const uint8_t*>(kSipDomain),
                       sizeof kSipDomain - 1, key.bytes.data(), key.bytes.size());
  } else {
    crypto_generichash_init(reinterpret_cast<crypto_generichash_state*>(state_), key.bytes.data(), key.bytes.size(), 32);
  }
}

MacKey::~MacKey() {
  sodium_memzero(state_, sizeof state_);
  if (!scratch_.empty()) sodium_memzero(scratch_.data(), scratch_.size());
}

void MacKey::Compute(std::string_view channel, const uint8_t* payload, size_t n, const uint8_t* ids, uint8_t* out) {
  if (mac_ == Mac::kSipHash) {
    // One-shot: channel 0x00 payload ids, gathered into one buffer (on the stack for a sample's
    // size, else kept across messages).
    const size_t len = channel.size() + 1 + n + 16;
    uint8_t small[512];
    if (len > sizeof small && scratch_.size() < len) scratch_.resize(len);
    uint8_t* p = len <= sizeof small ? small : scratch_.data();
    std::memcpy(p, channel.data(), channel.size());
    p[channel.size()] = 0;
    std::memcpy(p + channel.size() + 1, payload, n);
    std::memcpy(p + channel.size() + 1 + n, ids, 16);
    crypto_shorthash_siphashx24(out, p, len, state_);
    return;
  }
  // Keyed BLAKE2b-256: the key's block absorbed once (the state above), copied per message.
  crypto_generichash_state st = *reinterpret_cast<const crypto_generichash_state*>(state_);
  const uint8_t zero = 0;
  crypto_generichash_update(&st, reinterpret_cast<const uint8_t*>(kDomain), sizeof kDomain - 1);
  crypto_generichash_update(&st, &zero, 1);
  crypto_generichash_update(&st, reinterpret_cast<const uint8_t*>(channel.data()), channel.size());
  crypto_generichash_update(&st, &zero, 1);
  crypto_generichash_update(&st, payload, n);
  crypto_generichash_update(&st, ids, 16);
  crypto_generichash_final(&st, out, 32);
  sodium_memzero(&st, sizeof st);
}

}  // namespace detail

SiteKey ParseSiteKey(std::string_view text) {
  auto space = [](char c) { return c == '\n' || c == '\r' || c == ' ' || c == '\t'; };
  while (!text.empty() && space(text.back())) text.remove_suffix(1);
  while (!text.empty() && space(text.front())) text.remove_prefix(1);
  SiteKey k;
  size_t end = 0;
  while (end < text.size() && !space(text[end]) && text[end] != ':') ++end;
  if (end < text.size()) {  // a MAC's name first
    const std::string_view name = text.substr(0, end);
    if (name == "siphash") k.mac = Mac::kSipHash;
    else if (name == "blake2b") k.mac = Mac::kBlake2b;
    else throw std::invalid_argument("a site key is an optional MAC name (siphash or blake2b) and 64 hexadecimal digits: the word before the digits is neither");
    text.remove_prefix(end);
    if (!text.empty() && text[0] == ':') text.remove_prefix(1);
    while (!text.empty() && space(text.front())) text.remove_prefix(1);
  }
  if (text.size() != 64) throw std::invalid_argument("a site key is 64 hexadecimal digits (got " + std::to_string(text.size()) + " characters)");
  for (size_t i = 0; i < 32; ++i) {
    int v = 0;
    for (size_t j = 0; j < 2; ++j) {
      const char c = text[2 * i + j];
      int d = -1;
      if (c >= '0' && c <= '9') d = c - '0';
      else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
      else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
      if (d < 0) throw std::invalid_argument("a site key is 64 hexadecimal digits (a character that is not one)");
      v = v * 16 + d;
    }
    k.bytes[i] = static_cast<uint8_t>(v);
  }
  return k;
}

uint64_t SenderId(std::string_view role) {
  Init();
  uint8_t h[crypto_generichash_BYTES];
  crypto_generichash(h, sizeof h, reinterpret_cast<const uint8_t*>(role.data()), role.size(), nullptr, 0);
  return FromBe64(h);
}

Signer::Signer(const SiteKey& key, uint64_t sender_id, uint64_t first_counter)
    : key_(key), sender_(sender_id), counter_(first_counter) {}

Signer::~Signer() = default;

std::string Signer::Sign(std::string_view channel, std::string_view payload) {
  const size_t trailer = TrailerSize(key_.mac());
  std::string out;
  out.reserve(payload.size() + trailer);
  out.append(payload);
  uint8_t t[4 + 8 + 8 + 32];
  std::memcpy(t, TrailerMagic(key_.mac()), 4);
  Be64(sender_, t + 4);
  Be64(counter_++, t + 12);
  key_.Compute(channel, reinterpret_cast<const uint8_t*>(payload.data()), payload.size(), t + 4, t + 20);
  out.append(reinterpret_cast<const char*>(t), trailer);
  return out;
}

const char* VerdictName(Verdict v) {
  switch (v) {
    case Verdict::kValid: return "valid";
    case Verdict::kMissing: return "no trailer";
    case Verdict::kBadMac: return "bad MAC";
    case Verdict::kReplayed: return "replayed";
    case Verdict::kTooManySenders: return "too many senders";
  }
  return "?";
}

Verifier::Verifier(const SiteKey& key, size_t max_senders) : key_(key), max_senders_(max_senders) {}

Verifier::~Verifier() = default;

Verdict Verifier::Verify(std::string_view channel, const uint8_t* m, size_t size, size_t* payload_size, uint64_t* sender) {
  const size_t trailer = TrailerSize(key_.mac());
  if (size < trailer || std::memcmp(m + size - trailer, TrailerMagic(key_.mac()), 4) != 0) {
    ++counts_.missing;
    return Verdict::kMissing;
  }
  const size_t n = size - trailer;
  const uint8_t* t = m + n;
  uint8_t mac[32];
  key_.Compute(channel, m, n, t + 4, mac);
  const bool same = key_.mac() == Mac::kSipHash ? crypto_verify_16(mac, t + 20) == 0 : crypto_verify_32(mac, t + 20) == 0;  // constant time
  if (!same) {
    ++counts_.bad_mac;
    return Verdict::kBadMac;
  }
  const uint64_t id = FromBe64(t + 4), ctr = FromBe64(t + 12);
  auto it = window_.find(id);
  if (it == window_.end()) {
    if (window_.size() >= max_senders_) {
      ++counts_.too_many_senders;
      return Verdict::kTooManySenders;
    }
    it = window_.emplace(id, Window{ctr, 1}).first;
  } else {
    Window& w = it->second;
    if (ctr > w.highest) {
      const uint64_t shift = ctr - w.highest;
      w.seen = shift >= 64 ? 1 : (w.seen << shift) | 1;
      w.highest = ctr;
    } else {
      const uint64_t back = w.highest - ctr;
      if (back >= 64 || (w.seen >> back) & 1) {
        ++counts_.replayed;
        return Verdict::kReplayed;
      }
      w.seen |= uint64_t{1} << back;
    }
  }
  ++counts_.valid;
  *payload_size = n;
  if (sender) *sender = id;
  return Verdict::kValid;
}

}  // namespace mocap::link
