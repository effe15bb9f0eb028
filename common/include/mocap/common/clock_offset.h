#pragma once
// The offset between a receiver's clock and the clock its messages were stamped with (pure).
// Zero while they agree to within `resync_us` (live data: the offset would only be the latency);
// when a message is further off (a log played by lcm-logplayer, a sender without time sync) the
// offset becomes that message's, and again whenever it changes by more than `resync_us`. The
// receiver then judges ages on the messages' timeline: now - offset().
#include <cstdint>
#include <cstdlib>

namespace mocap {

class ClockOffset {
 public:
  explicit ClockOffset(int64_t resync_us = 2000000) : resync_(resync_us) {}
  /// A message stamped `stamp_us`, received at `receive_us`. Returns true when the offset changed.
  /// A stamp so far off that the difference would overflow is ignored (false).
  bool Update(int64_t receive_us, int64_t stamp_us) {
    int64_t d = 0, change = 0;
    if (__builtin_sub_overflow(receive_us, stamp_us, &d) || __builtin_sub_overflow(d, offset_, &change) ||
        d == INT64_MIN || change == INT64_MIN)
      return false;
    if (std::llabs(change) <= resync_) return false;
    offset_ = std::llabs(d) > resync_ ? d : 0;
    return true;
  }
  /// Receive clock minus the messages' clock, us.
  int64_t offset() const { return offset_; }

 private:
  int64_t resync_;
  int64_t offset_ = 0;
};

}  // namespace mocap
