#pragma once
// Receives LCM messages from an udpm:// multicast group many datagrams per system call
// (recvmmsg). LCM's own receive path costs several system calls and a lock hand-off between its
// receive thread and handle() per message; at 150k samples/s that is what fills a fusion process's
// core. This speaks LCM's UDP multicast protocol (receive only): short messages, "LC02": magic,
// sequence number, NUL-terminated channel, payload; fragmented ones, "LC03": magic, sequence number,
// payload size, fragment offset, fragment number, fragment count, then (fragment 0) the channel and
// the data. Publishing stays with lcm::LCM, so everything else on the network is unchanged.
#include <netinet/in.h>

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace mocap::io {

struct UdpmAddress {
  std::string group = "239.255.76.67";
  int port = 7667;
  int recv_buf_size = 0;  // bytes, 0 = the system's default
};
/// Parses "udpm://ADDR:PORT?opt=v&..." (the options LCM knows; recv_buf_size is used, ttl ignored:
/// receive only). False for another provider; throws std::invalid_argument for a malformed one.
bool ParseUdpmUrl(const std::string& url, UdpmAddress* out);

class UdpmReceiver {
 public:
  /// Joins the group on the port (SO_REUSEADDR, as LCM: every process on the machine receives).
  /// Throws std::runtime_error naming the address on failure.
  explicit UdpmReceiver(const UdpmAddress& address);
  ~UdpmReceiver();
  UdpmReceiver(const UdpmReceiver&) = delete;
  UdpmReceiver& operator=(const UdpmReceiver&) = delete;

  int fd() const { return fd_; }
  using Handler = std::function<void(const std::string& channel, const uint8_t* data, int size)>;
  /// Reads the datagrams waiting (at most max_batches x 64), without blocking; calls `handler` for
  /// each complete message. Returns the number of messages delivered.
  int Drain(const Handler& handler, int max_batches = 16);

  struct Counters {
    int64_t datagrams = 0, messages = 0, malformed = 0, fragments_dropped = 0;
  };
  const Counters& counters() const { return counters_; }

 private:
  void OnDatagram(const uint8_t* p, size_t n, const sockaddr_in& from, const Handler& handler);
  struct Partial {
    std::string channel;
    std::vector<uint8_t> data;
    std::vector<bool> have;
    int remaining = 0;
  };
  int fd_ = -1;
  std::vector<std::vector<uint8_t>> bufs_;
  std::vector<sockaddr_in> from_;
  // Fragmented messages being reassembled, by sender (address, port) and sequence number; one
  // per sender (LCM sends a message's fragments back to back: a new one means the old is lost).
  std::map<std::pair<uint32_t, uint16_t>, std::pair<uint32_t, Partial>> partial_;
  Counters counters_;
};

}  // namespace mocap::io
