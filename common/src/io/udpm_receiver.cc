#include "mocap/io/udpm_receiver.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace mocap::io {

namespace {

constexpr uint32_t kShortMagic = 0x4c433032;  // "LC02"
constexpr uint32_t kLongMagic = 0x4c433033;   // "LC03"
constexpr int kBatch = 64;
constexpr size_t kDatagram = 65536;

uint32_t U32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
uint16_t U16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }

}  // namespace

bool ParseUdpmUrl(const std::string& url, UdpmAddress* out) {
  const std::string scheme = "udpm://";
  if (url.compare(0, scheme.size(), scheme) != 0) return false;
  UdpmAddress a;
  std::string rest = url.substr(scheme.size());
  std::string opts;
  const size_t q = rest.find('?');
  if (q != std::string::npos) {
    opts = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (!rest.empty()) {
    const size_t colon = rest.find(':');
    a.group = rest.substr(0, colon);
    if (colon != std::string::npos) {
      char* end = nullptr;
      const long port = std::strtol(rest.c_str() + colon + 1, &end, 10);
      if (*end || port < 1 || port > 65535) throw std::invalid_argument("lcm_url: bad port in '" + url + "'");
      a.port = static_cast<int>(port);
    }
  }
  in_addr ia{};
  if (inet_pton(AF_INET, a.group.c_str(), &ia) != 1 || (ntohl(ia.s_addr) >> 28) != 14)
    throw std::invalid_argument("lcm_url: '" + a.group + "' is not an IPv4 multicast address");
  for (size_t at = 0; at < opts.size();) {
    size_t amp = opts.find('&', at);
    if (amp == std::string::npos) amp = opts.size();
    const std::string kv = opts.substr(at, amp - at);
    const size_t eq = kv.find('=');
    if (kv.substr(0, eq) == "recv_buf_size" && eq != std::string::npos) {
      char* end = nullptr;
      const long v = std::strtol(kv.c_str() + eq + 1, &end, 10);
      if (*end || v < 0) throw std::invalid_argument("lcm_url: bad recv_buf_size in '" + url + "'");
      a.recv_buf_size = static_cast<int>(v);
    }
    at = amp + 1;
  }
  *out = a;
  return true;
}

UdpmReceiver::UdpmReceiver(const UdpmAddress& a) : bufs_(kBatch, std::vector<uint8_t>(kDatagram)), from_(kBatch) {
  const std::string where = a.group + ":" + std::to_string(a.port);
  fd_ = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd_ < 0) throw std::runtime_error("udpm " + where + ": socket: " + std::strerror(errno));
  const int one = 1;
  setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (a.recv_buf_size > 0) setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &a.recv_buf_size, sizeof a.recv_buf_size);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_ANY);
  addr.sin_port = htons(static_cast<uint16_t>(a.port));
  ip_mreq mreq{};
  inet_pton(AF_INET, a.group.c_str(), &mreq.imr_multiaddr);
  mreq.imr_interface.s_addr = htonl(INADDR_ANY);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
    const std::string e = std::strerror(errno);
    close(fd_);
    throw std::runtime_error("udpm " + where + ": cannot join the group: " + e +
                             " (is there a multicast route? ip route add 224.0.0.0/4 dev lo)");
  }
  fcntl(fd_, F_SETFL, fcntl(fd_, F_GETFL) | O_NONBLOCK);
}

UdpmReceiver::~UdpmReceiver() {
  if (fd_ >= 0) close(fd_);
}

int UdpmReceiver::Drain(const Handler& handler, int max_batches) {
  const int64_t before = counters_.messages;
  mmsghdr msgs[kBatch];
  iovec iov[kBatch];
  // At most max_batches: the caller's timers (the posture tick) run between calls.
  for (int batch = 0; batch < max_batches; ++batch) {
    for (int i = 0; i < kBatch; ++i) {
      iov[i] = {bufs_[i].data(), kDatagram};
      msgs[i] = {};
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_name = &from_[i];
      msgs[i].msg_hdr.msg_namelen = sizeof(sockaddr_in);
    }
    const int n = recvmmsg(fd_, msgs, kBatch, MSG_DONTWAIT, nullptr);
    if (n <= 0) break;  // EAGAIN: nothing more waiting (or an error: the caller polls again)
    for (int i = 0; i < n; ++i) {
      ++counters_.datagrams;
      if (msgs[i].msg_hdr.msg_flags & MSG_TRUNC) {
        ++counters_.malformed;
        continue;
      }
      OnDatagram(bufs_[i].data(), msgs[i].msg_len, from_[i], handler);
    }
    if (n < kBatch) break;
  }
  return static_cast<int>(counters_.messages - before);
}

void UdpmReceiver::OnDatagram(const uint8_t* p, size_t n, const sockaddr_in& from, const Handler& handler) {
  if (n < 8) {
    ++counters_.malformed;
    return;
  }
  const uint32_t magic = U32(p), seq = U32(p + 4);
  if (magic == kShortMagic) {
    const uint8_t* end = static_cast<const uint8_t*>(std::memchr(p + 8, 0, n - 8));
    if (!end) {
      ++counters_.malformed;
      return;
    }
    const std::string channel(reinterpret_cast<const char*>(p + 8), static_cast<size_t>(end - (p + 8)));
    ++counters_.messages;
    handler(channel, end + 1, static_cast<int>(p + n - (end + 1)));
    return;
  }
  if (magic != kLongMagic || n < 20) {
    ++counters_.malformed;
    return;
  }
  const uint32_t size = U32(p + 8), offset = U32(p + 12);
  const uint16_t frag = U16(p + 16), count = U16(p + 18);
  if (count == 0 || frag >= count || size > (64u << 20)) {
    ++counters_.malformed;
    return;
  }
  const auto key = std::make_pair(from.sin_addr.s_addr, from.sin_port);
  auto it = partial_.find(key);
  if (it != partial_.end() && it->second.first != seq) {
    counters_.fragments_dropped += it->second.second.remaining;  // a new message: the old is lost
    partial_.erase(it);
    it = partial_.end();
  }
  if (it == partial_.end()) {
    Partial part;
    part.data.resize(size);
    part.have.assign(count, false);
    part.remaining = count;
    it = partial_.emplace(key, std::make_pair(seq, std::move(part))).first;
  }
  Partial& part = it->second.second;
  if (part.have.size() != count || part.data.size() != size) {
    ++counters_.malformed;
    partial_.erase(it);
    return;
  }
  const uint8_t* data = p + 20;
  size_t len = n - 20;
  if (frag == 0) {
    const uint8_t* end = static_cast<const uint8_t*>(std::memchr(data, 0, len));
    if (!end) {
      ++counters_.malformed;
      partial_.erase(it);
      return;
    }
    part.channel.assign(reinterpret_cast<const char*>(data), static_cast<size_t>(end - data));
    len -= static_cast<size_t>(end + 1 - data);
    data = end + 1;
  }
  if (part.have[frag]) return;  // a duplicate
  if (static_cast<uint64_t>(offset) + len > size) {
    ++counters_.malformed;
    partial_.erase(it);
    return;
  }
  std::memcpy(part.data.data() + offset, data, len);
  part.have[frag] = true;
  if (--part.remaining > 0) return;
  ++counters_.messages;
  const Partial done = std::move(part);
  partial_.erase(it);
  handler(done.channel, done.data.data(), static_cast<int>(done.data.size()));
}

}  // namespace mocap::io
