#include "mocap/io/lcm_log.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace mocap::io {

namespace {

uint32_t U32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
int64_t I64(const unsigned char* p) {
  return static_cast<int64_t>((uint64_t{U32(p)} << 32) | uint64_t{U32(p + 4)});
}
void PutU32(unsigned char* p, uint32_t v) {
  p[0] = static_cast<unsigned char>(v >> 24), p[1] = static_cast<unsigned char>(v >> 16);
  p[2] = static_cast<unsigned char>(v >> 8), p[3] = static_cast<unsigned char>(v);
}
void PutI64(unsigned char* p, int64_t v) {
  PutU32(p, static_cast<uint32_t>(static_cast<uint64_t>(v) >> 32));
  PutU32(p + 4, static_cast<uint32_t>(static_cast<uint64_t>(v)));
}
constexpr int kHeader = 28;

}  // namespace

LcmLogReader::LcmLogReader(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "rb");
  if (!f_) throw std::runtime_error("cannot read " + path + ": " + std::strerror(errno));
  if (std::fseek(f_, 0, SEEK_END) == 0) {
    size_ = std::ftell(f_);
    std::fseek(f_, 0, SEEK_SET);
  }
  // A file is read through a read-only mapping (no copy per read call); a pipe through stdio.
  if (size_ > 0) {
    void* m = mmap(nullptr, static_cast<size_t>(size_), PROT_READ, MAP_PRIVATE, fileno(f_), 0);
    if (m != MAP_FAILED) {
      map_ = static_cast<const uint8_t*>(m);
      madvise(m, static_cast<size_t>(size_), MADV_SEQUENTIAL);
    }
  }
  if (!map_) {
    buf_.resize(1 << 20);
    std::setvbuf(f_, buf_.data(), _IOFBF, buf_.size());
  }
}

LcmLogReader::~LcmLogReader() {
  if (map_) munmap(const_cast<uint8_t*>(map_), static_cast<size_t>(size_));
  if (f_) std::fclose(f_);
}

size_t LcmLogReader::ReadBytes(void* dst, size_t n) {
  if (!map_) return std::fread(dst, 1, n, f_);
  const size_t left = static_cast<size_t>(size_ - pos_);
  const size_t k = std::min(n, left);
  std::memcpy(dst, map_ + pos_, k);
  pos_ += static_cast<int64_t>(k);
  return k;
}

bool LcmLogReader::SeekTo(int64_t at) {
  if (!map_) return std::fseek(f_, at, SEEK_SET) == 0;
  if (at < 0 || at > size_) return false;
  pos_ = at;
  return true;
}

bool LcmLogReader::Fail(int64_t at, const std::string& what) {
  damage_offset_ = at;
  damage_ = path_ + ": " + what + " at byte " + std::to_string(at);
  return false;
}

bool LcmLogReader::ReadHeader(LogEvent* ev, int32_t* data_len) {
  if (damaged()) return false;
  unsigned char h[kHeader];
  const int64_t at = offset_;
  const size_t n = ReadBytes(h, kHeader);
  if (n == 0) return false;  // the clean end
  if (n < static_cast<size_t>(kHeader))
    return Fail(at, "truncated event header (" + std::to_string(n) + " of " + std::to_string(kHeader) + " bytes)");
  if (U32(h) != kSync) return Fail(at, "no event sync word (corrupt log)");
  const int32_t cl = static_cast<int32_t>(U32(h + 20)), dl = static_cast<int32_t>(U32(h + 24));
  if (cl < 1 || cl > kMaxChannel) return Fail(at, "impossible channel length " + std::to_string(cl) + " (corrupt log)");
  if (dl < 0 || dl > kMaxData) return Fail(at, "impossible data length " + std::to_string(dl) + " (corrupt log)");
  if (size_ >= 0 && at + kHeader + cl + dl > size_)
    return Fail(at, "truncated event (" + std::to_string(kHeader + cl + dl) + " bytes, " +
                        std::to_string(size_ - at) + " left)");
  ev->eventnum = I64(h + 4);
  ev->timestamp = I64(h + 12);
  ev->offset = at;
  ev->channel.resize(static_cast<size_t>(cl));
  if (ReadBytes(ev->channel.data(), static_cast<size_t>(cl)) != static_cast<size_t>(cl))
    return Fail(at, "truncated channel name");
  if (!channels::IsValidLcmChannel(ev->channel)) return Fail(at, "unprintable channel name (corrupt log)");
  offset_ = at + kHeader + cl;
  *data_len = dl;
  return true;
}

bool LcmLogReader::Next(LogEvent* ev, const std::function<bool(const std::string&)>& want) {
  int32_t dl = 0;
  if (!ReadHeader(ev, &dl)) return false;
  if (!want(ev->channel)) {
    ev->data.clear();
    // Mapped: a skip is free (ReadHeader checked the data are in the file); a pipe: read past them.
    if (map_) {
      SeekTo(offset_ + dl);
    } else {
      for (int32_t left = dl; left > 0;) {
        char scratch[4096];
        const size_t k = std::min<size_t>(sizeof scratch, static_cast<size_t>(left));
        if (ReadBytes(scratch, k) != k) return Fail(ev->offset, "truncated event data");
        left -= static_cast<int32_t>(k);
      }
    }
    offset_ += dl;
    return true;
  }
  ev->data.resize(static_cast<size_t>(dl));
  if (dl > 0 && ReadBytes(ev->data.data(), static_cast<size_t>(dl)) != static_cast<size_t>(dl))
    return Fail(ev->offset, "truncated event data");
  offset_ += dl;
  return true;
}

bool LcmLogReader::Next(LogEvent* ev) {
  int32_t dl = 0;
  if (!ReadHeader(ev, &dl)) return false;
  ev->data.resize(static_cast<size_t>(dl));
  if (dl > 0 && ReadBytes(ev->data.data(), static_cast<size_t>(dl)) != static_cast<size_t>(dl))
    return Fail(ev->offset, "truncated event data");
  offset_ += dl;
  return true;
}

bool LcmLogReader::Resync() {
  if (!damaged()) return true;
  if (size_ < 0) return false;  // a pipe cannot be searched
  for (int64_t p = damage_offset_ + 1; p + kHeader <= size_;) {
    if (!SeekTo(p)) return false;
    // Find the next sync word from p.
    uint32_t w = 0;
    int64_t q = p;
    int got = 0;
    for (unsigned char c; ReadBytes(&c, 1) == 1;) {
      w = (w << 8) | c;
      ++q;
      if (++got >= 4 && w == kSync) break;
    }
    if (w != kSync) return false;
    const int64_t start = q - 4;
    unsigned char h[kHeader - 4];
    if (ReadBytes(h, sizeof h) == sizeof h) {
      const int32_t cl = static_cast<int32_t>(U32(h + 16)), dl = static_cast<int32_t>(U32(h + 20));
      if (cl >= 1 && cl <= kMaxChannel && dl >= 0 && dl <= kMaxData && start + kHeader + cl + dl <= size_) {
        SeekTo(start);
        skipped_ += start - damage_offset_;
        offset_ = start;
        damage_.clear();
        damage_offset_ = -1;
        return true;
      }
    }
    p = start + 1;
  }
  return false;
}

namespace {
bool NonEmptyFile(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && (!S_ISREG(st.st_mode) || st.st_size > 0);
}
}  // namespace

std::string NextFreeLogName(const std::string& path) {
  if (!NonEmptyFile(path)) return path;
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  const bool has_ext = dot != std::string::npos && dot > (slash == std::string::npos ? 0 : slash + 1);
  const std::string stem = has_ext ? path.substr(0, dot) : path, ext = has_ext ? path.substr(dot) : "";
  for (int n = 1; n < 100000; ++n) {
    const std::string p = stem + "." + std::to_string(n) + ext;
    if (!NonEmptyFile(p)) return p;
  }
  throw std::runtime_error("cannot write " + path + ": 100000 numbered files exist");
}

LcmLogWriter::LcmLogWriter(const std::string& path, LogOpen mode, size_t max_buffer)
    : path_(mode == LogOpen::kNew ? NextFreeLogName(path) : path), max_buffer_(std::max<size_t>(max_buffer, 1 << 16)) {
  if (mode == LogOpen::kAppend && NonEmptyFile(path_)) {
    // The end of the last whole event; a torn event after it (a killed writer) is cut off.
    int64_t good_end = 0, last_num = -1, events = 0;
    {
      LcmLogReader r(path_);
      LogEvent ev;
      for (;;) {
        while (r.Next(&ev, [](const std::string&) { return false; })) {
          good_end = r.offset();
          last_num = ev.eventnum;
          ++events;
        }
        if (!r.damaged() || !r.Resync()) break;
      }
    }
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd_ < 0) throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
    const int64_t size = ::lseek(fd_, 0, SEEK_END);
    if (size > good_end) {
      if (::ftruncate(fd_, good_end) != 0) {
        const int e = errno;
        ::close(fd_);
        throw std::runtime_error("cannot write " + path_ + ": cutting its torn end: " + std::strerror(e));
      }
      torn_cut_ = size - good_end;
    }
    ::lseek(fd_, good_end, SEEK_SET);
    committed_ = start_size_ = good_end;
    next_ = last_num + 1;
    appended_after_ = events;
  } else {
    const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (mode == LogOpen::kTruncate ? O_TRUNC : 0);
    fd_ = ::open(path_.c_str(), flags, 0644);
    if (fd_ < 0) throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
    if (mode != LogOpen::kTruncate) {
      committed_ = start_size_ = ::lseek(fd_, 0, SEEK_END);  // kAppend to an empty file, kNew
    }
  }
  buf_.reserve(1 << 20);
}

LcmLogWriter::~LcmLogWriter() {
  if (fd_ >= 0) {
    Flush();
    ::close(fd_);
  }
}

void LcmLogWriter::Write(const std::string& channel, int64_t timestamp, const void* data, size_t size) {
  // Never write what the reader would refuse.
  if (!channels::IsValidLcmChannel(channel))
    throw std::invalid_argument(path_ + ": channel name '" + channel.substr(0, 80) + "' is not 1-63 printable characters");
  if (size > static_cast<size_t>(LcmLogReader::kMaxData))
    throw std::invalid_argument(path_ + ": an event of " + std::to_string(size) + " bytes is more than a log holds");
  const size_t n = kHeader + channel.size() + size;
  if (buf_.size() + n > max_buffer_ && !error_.empty()) {
    ++dropped_events_;  // the disk refuses and the buffer is full: this event is lost, and counted
    return;
  }
  unsigned char h[kHeader];
  PutU32(h, LcmLogReader::kSync);
  PutI64(h + 4, next_++);
  PutI64(h + 12, timestamp);
  PutU32(h + 20, static_cast<uint32_t>(channel.size()));
  PutU32(h + 24, static_cast<uint32_t>(size));
  buf_.insert(buf_.end(), reinterpret_cast<const char*>(h), reinterpret_cast<const char*>(h) + kHeader);
  buf_.insert(buf_.end(), channel.begin(), channel.end());
  if (size) buf_.insert(buf_.end(), static_cast<const char*>(data), static_cast<const char*>(data) + size);
  ++buf_events_;
  if (buf_.size() >= (1 << 20) && error_.empty()) Flush();
}

bool LcmLogWriter::Flush() {
  if (fd_ < 0) return false;
  size_t done = 0;
  while (done < buf_.size()) {
    const ssize_t k = ::write(fd_, buf_.data() + done, buf_.size() - done);
    if (k > 0) {
      done += static_cast<size_t>(k);
      continue;
    }
    if (k < 0 && errno == EINTR) continue;
    const int e = k < 0 ? errno : ENOSPC;
    // Cut the file back to the last whole event: what was written of this buffer goes again later.
    if (::ftruncate(fd_, committed_) != 0 || ::lseek(fd_, committed_, SEEK_SET) != committed_) {
      error_ = std::string(std::strerror(e)) + "; and the file could not be cut back: " + std::strerror(errno);
    } else {
      error_ = std::strerror(e);
    }
    ++write_errors_;
    return false;
  }
  committed_ += static_cast<int64_t>(buf_.size());
  written_events_ += static_cast<int64_t>(buf_events_);
  buf_.clear();
  buf_events_ = 0;
  error_.clear();
  return true;
}

void LcmLogWriter::Close() {
  if (fd_ < 0) return;
  const bool ok = Flush();
  const int64_t lost = dropped_events_ + static_cast<int64_t>(buf_events_);
  const std::string why = error_;
  const bool closed = ::close(fd_) == 0;
  fd_ = -1;
  if (!ok || lost > 0 || !closed)
    throw std::runtime_error("cannot write " + path_ + ": " + (why.empty() ? std::strerror(errno) : why) + " (" +
                             std::to_string(lost) + " events not written)");
}

}  // namespace mocap::io
