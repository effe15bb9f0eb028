#pragma once
// Serial ports for the daemons: raw 8N1, non-blocking, at a standard baud rate.
#include <string>

namespace mocap::io {

/// 4800 ... 921600.
bool IsSupportedBaud(int baud);
/// Opens `path` raw (termios cfmakeraw, CLOCAL|CREAD, VMIN=VTIME=0) at `baud`, O_NONBLOCK and
/// O_CLOEXEC. Returns the fd, or -1 with *error set ("open PATH: reason"). A non-tty (a FIFO) is
/// accepted as it is.
int OpenRawSerial(const std::string& path, int baud, std::string* error);

/// Lines from a non-blocking fd (a serial port): what is read is buffered and split at '\n', a
/// trailing '\r' removed. The daemons' one reading loop for their devices.
class SerialLines {
 public:
  enum class Status {
    kLine,      // *line holds the next line
    kNothing,   // no complete line within the wait (or a signal)
    kOverlong,  // max_buffer bytes without a line end: dropped (garbage); call again
    kLost,      // the device went away (hangup, EOF, read or poll error): *why says which
  };
  explicit SerialLines(size_t max_buffer = 4096) : max_(max_buffer) {}
  /// Waits at most timeout_ms for data when no complete line is buffered.
  Status Next(int fd, std::string* line, std::string* why, int timeout_ms = 100);
  /// Forget what is buffered (a reopened device).
  void Clear() { buf_.clear(); }

 private:
  size_t max_;
  std::string buf_;
};

}  // namespace mocap::io
