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

}  // namespace mocap::io
