#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "mocap/io/clock.h"
#include "mocap/io/serial.h"
#include "mocap/io/throttled_log.h"

namespace mocap::io {

namespace {
int64_t Read(clockid_t id) {
  timespec ts;
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

speed_t BaudConstant(int baud) {
  switch (baud) {
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    default: return B921600;
  }
}
}  // namespace

int64_t NowUtime() { return Read(CLOCK_REALTIME); }
int64_t MonotonicUs() { return Read(CLOCK_MONOTONIC); }

void ThrottledLog::Warn(const std::string& key, const std::string& msg) {
  const int64_t now = MonotonicUs();
  Entry& e = last_[key];
  ++e.suppressed;
  if (now - e.t < 1000000) return;
  std::fprintf(stderr, "%s: %s", program_.c_str(), msg.c_str());
  if (e.suppressed > 1) std::fprintf(stderr, " (%ld times)", e.suppressed);
  std::fprintf(stderr, "\n");
  e.t = now;
  e.suppressed = 0;
}

void ThrottledLog::Info(const std::string& msg) { std::fprintf(stderr, "%s: %s\n", program_.c_str(), msg.c_str()); }

bool IsSupportedBaud(int baud) {
  for (int b : {4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600})
    if (b == baud) return true;
  return false;
}

int OpenRawSerial(const std::string& path, int baud, std::string* error) {
  const int fd = open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    *error = "open " + path + ": " + std::strerror(errno);
    return -1;
  }
  termios t{};
  if (tcgetattr(fd, &t) == 0) {
    cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    cfsetispeed(&t, BaudConstant(baud));
    cfsetospeed(&t, BaudConstant(baud));
    tcsetattr(fd, TCSANOW, &t);
  }
  return fd;
}

SerialLines::Status SerialLines::Next(int fd, std::string* line, std::string* why, int timeout_ms) {
  while (true) {
    const size_t nl = buf_.find('\n');
    if (nl != std::string::npos) {
      line->assign(buf_, 0, nl);
      buf_.erase(0, nl + 1);
      if (!line->empty() && line->back() == '\r') line->pop_back();
      return Status::kLine;
    }
    if (buf_.size() > max_) {
      buf_.clear();
      return Status::kOverlong;
    }
    pollfd p{fd, POLLIN, 0};
    const int r = poll(&p, 1, timeout_ms);
    if (r == 0) return Status::kNothing;
    if (r < 0) {
      if (errno == EINTR) return Status::kNothing;
      *why = std::string("poll: ") + std::strerror(errno);
      return Status::kLost;
    }
    if ((p.revents & (POLLHUP | POLLERR | POLLNVAL)) && !(p.revents & POLLIN)) {
      // A pty whose master closed (a USB adapter pulled) reports a hangup, and a non-blocking
      // read then says EAGAIN forever: the device is gone.
      *why = "hangup";
      return Status::kLost;
    }
    char chunk[512];
    const ssize_t n = read(fd, chunk, sizeof chunk);
    if (n > 0) {
      buf_.append(chunk, static_cast<size_t>(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return Status::kNothing;
    *why = n == 0 ? "device closed" : std::string("read: ") + std::strerror(errno);
    return Status::kLost;
  }
}

}  // namespace mocap::io
