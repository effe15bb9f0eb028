#include "mocap/io/line_reader.h"

#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>

namespace mocap::io {

LineReader::LineReader(const std::string& path) : path_(path) {
  gzFile f = path == "-" ? gzdopen(dup(STDIN_FILENO), "rb") : gzopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
  gzbuffer(f, 1 << 17);
  gz_ = f;
}

LineReader::~LineReader() {
  if (gz_) gzclose(static_cast<gzFile>(gz_));
}

bool LineReader::Fill() {
  if (eof_) return false;
  if (pos_ > 0) {
    buf_.erase(0, pos_);
    pos_ = 0;
  }
  const size_t old = buf_.size();
  buf_.resize(old + (1 << 16));
  const int n = gzread(static_cast<gzFile>(gz_), &buf_[old], 1 << 16);
  if (n < 0) {
    int err = 0;
    const char* msg = gzerror(static_cast<gzFile>(gz_), &err);
    buf_.resize(old);
    throw std::runtime_error(path_ + ": read error: " + (msg ? msg : "unknown"));
  }
  buf_.resize(old + static_cast<size_t>(n));
  if (n == 0) {
    eof_ = true;
    // A truncated gzip stream reads as a short file; zlib reports it here.
    int err = 0;
    const char* msg = gzerror(static_cast<gzFile>(gz_), &err);
    if (err != Z_OK && err != Z_STREAM_END)
      throw std::runtime_error(path_ + ": corrupt or truncated: " + (msg ? msg : "unknown"));
  }
  return n > 0;
}

bool LineReader::Next(std::string* line) {
  while (true) {
    const size_t nl = buf_.find('\n', pos_);
    if (nl != std::string::npos) {
      size_t end = nl;
      if (end > pos_ && buf_[end - 1] == '\r') --end;
      line->assign(buf_, pos_, end - pos_);
      pos_ = nl + 1;
      ++line_number_;
      return true;
    }
    if (!Fill()) {
      if (pos_ < buf_.size()) {  // last line without '\n'
        size_t end = buf_.size();
        if (buf_[end - 1] == '\r') --end;
        line->assign(buf_, pos_, end - pos_);
        pos_ = buf_.size();
        ++line_number_;
        return true;
      }
      return false;
    }
  }
}

std::string ReadFile(const std::string& path) {
  LineReader r(path);
  std::string all, line;
  while (r.Next(&line)) {
    all += line;
    all += '\n';
  }
  return all;
}

void WriteFile(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
  const bool wrote = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0;
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !closed) throw std::runtime_error("cannot write " + path + ": " + std::strerror(wrote ? errno : err));
}

std::string CannotWrite(const std::string& path, const std::string& fallback) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return "cannot write " + path + ": " + std::strerror(errno);
  ::close(fd);
  return "cannot write " + path + ": " + fallback;
}

}  // namespace mocap::io
