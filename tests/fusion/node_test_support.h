#pragma once
// Driving mocap-fusiond's node in-process: a virtual clock and messages handed over directly.
#include <cstdint>
#include <string>
#include <vector>

#include "fusion_node.h"

namespace mocap::fusion::test {

// The node's clock, advanced by the test.
struct TestClock : NodeClock {
  int64_t t = 0;
  int64_t Wall() const override { return 1700000000000000 + t; }
  int64_t Mono() const override { return 1000000 + t; }
};

// Encodes `m` and hands it to the node as LCM would have delivered it on `channel`.
template <typename Msg>
void Hand(FusionNode& node, const std::string& channel, const Msg& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  node.Deliver(channel, buf.data(), static_cast<int>(buf.size()));
}

}  // namespace mocap::fusion::test
