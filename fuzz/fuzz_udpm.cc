// LCM's UDP multicast reassembly (io::UdpmReassembler) on a sequence of datagrams: each record of
// the input is [length: 2 bytes][sender: 1 byte][time step, ms: 1 byte][datagram]. Small limits so
// that the caps are reached; after every datagram the bytes and partials held must be within them,
// and every delivered message must have a valid channel.
#include <cstdint>

#include "fuzz_support.h"
#include "mocap/common/channels.h"
#include "mocap/io/udpm_receiver.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocap::io::UdpmLimits lim;
  lim.max_message_bytes = 4096;
  lim.max_partial_bytes = 8192;
  lim.max_partials = 4;
  lim.partial_timeout_us = 50000;
  mocap::io::UdpmReassembler rx(lim);
  int64_t now = 0, delivered = 0;
  const mocap::io::UdpmReassembler::Handler handler = [&](const std::string& ch, const uint8_t* d, int n) {
    if (!mocap::channels::IsValidLcmChannel(ch)) mocap::fuzz::Finding("delivered an invalid channel");
    if (n < 0 || (n > 0 && d == nullptr)) mocap::fuzz::Finding("delivered a bad buffer");
    volatile uint8_t sink = 0;
    for (int i = 0; i < n; ++i) sink = sink ^ d[i];
    ++delivered;
  };
  size_t at = 0;
  while (at + 4 <= size) {
    const size_t len = std::min<size_t>(static_cast<size_t>(data[at] << 8 | data[at + 1]), size - at - 4);
    const uint64_t source = data[at + 2] % 8;
    now += data[at + 3] * 1000;
    rx.Feed(data + at + 4, len, source, now, handler);
    if (rx.partial_bytes() > lim.max_partial_bytes) mocap::fuzz::Finding("held bytes beyond the budget");
    if (rx.partials() > static_cast<size_t>(lim.max_partials)) mocap::fuzz::Finding("partials beyond the cap");
    at += 4 + len;
  }
  rx.Expire(now + 1000000);
  if (rx.partials() != 0 || rx.partial_bytes() != 0) mocap::fuzz::Finding("expired partials still held");
  if (rx.counters().messages != delivered) mocap::fuzz::Finding("messages counter differs from deliveries");
  return 0;
}
