#include "mocap/io/lcm_log.h"

#include <sys/mman.h>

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

LcmLogWriter::LcmLogWriter(const std::string& path) : path_(path), buf_(1 << 20) {
  f_ = std::fopen(path.c_str(), "wb");
  if (!f_) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
  std::setvbuf(f_, buf_.data(), _IOFBF, buf_.size());
}

LcmLogWriter::~LcmLogWriter() {
  if (f_) std::fclose(f_);
}

void LcmLogWriter::Write(const std::string& channel, int64_t timestamp, const void* data, size_t size) {
  // Never write what the reader would refuse.
  if (!channels::IsValidLcmChannel(channel))
    throw std::invalid_argument(path_ + ": channel name '" + channel.substr(0, 80) + "' is not 1-63 printable characters");
  unsigned char h[kHeader];
  PutU32(h, LcmLogReader::kSync);
  PutI64(h + 4, next_++);
  PutI64(h + 12, timestamp);
  PutU32(h + 20, static_cast<uint32_t>(channel.size()));
  PutU32(h + 24, static_cast<uint32_t>(size));
  if (std::fwrite(h, 1, kHeader, f_) != kHeader || std::fwrite(channel.data(), 1, channel.size(), f_) != channel.size() ||
      (size && std::fwrite(data, 1, size, f_) != size))
    failed_ = true;
}

void LcmLogWriter::Close() {
  if (!f_) return;
  const bool ok = std::fflush(f_) == 0 && !failed_;
  std::fclose(f_);
  f_ = nullptr;
  if (!ok) throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
}

}  // namespace mocap::io
