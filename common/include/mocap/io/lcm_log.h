#pragma once
// LCM log files (the lcm-logger format), read defensively and written deterministically.
//
// An event on disk (big-endian): u32 sync 0xEDA1DA01, i64 event number, i64 timestamp (us since
// the Unix epoch, when the logger received it), i32 channel length, i32 data length, channel bytes,
// data bytes. lcm::LogFile trusts the lengths it reads; this reader checks every header against
// bounds and the bytes left in the file, so a truncated or corrupt log ends with a message naming
// the byte offset of the damage instead of a huge allocation or a garbage event.
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "mocap/common/channels.h"

namespace mocap::io {

struct LogEvent {
  int64_t eventnum = 0;
  int64_t timestamp = 0;  // us since the Unix epoch
  std::string channel;
  std::vector<uint8_t> data;
  int64_t offset = 0;     // byte offset of the event's sync word in the file
};

class LcmLogReader {
 public:
  static constexpr uint32_t kSync = 0xEDA1DA01u;
  // Channel names: channels::IsValidLcmChannel, the rule the receivers and the recorder apply.
  static constexpr int32_t kMaxChannel = static_cast<int32_t>(channels::kMaxLcmChannel);
  static constexpr int32_t kMaxData = 256 << 20;      // bytes

  /// Throws std::runtime_error("cannot read PATH: reason") when the file cannot be opened.
  explicit LcmLogReader(const std::string& path);
  ~LcmLogReader();
  LcmLogReader(const LcmLogReader&) = delete;
  LcmLogReader& operator=(const LcmLogReader&) = delete;

  /// The next event. False at the clean end of the file, or at damage (then damaged() is true
  /// and damage() says what and where).
  bool Next(LogEvent* ev);
  /// The same, but the data are read only when `want(channel)` says so (else ev->data is empty
  /// and they are skipped: a scan that needs the channels).
  bool Next(LogEvent* ev, const std::function<bool(const std::string& channel)>& want);
  /// After damage: searches forward for the next event whose header is valid and goes on from
  /// there. False when there is none (the end of the file). skipped_bytes() grows by the gap.
  bool Resync();

  bool damaged() const { return !damage_.empty(); }
  const std::string& damage() const { return damage_; }
  int64_t damage_offset() const { return damage_offset_; }
  int64_t skipped_bytes() const { return skipped_; }
  int64_t offset() const { return offset_; }  // bytes consumed so far
  int64_t size() const { return size_; }      // file size, bytes (-1 for a pipe)
  const std::string& path() const { return path_; }

 private:
  bool ReadHeader(LogEvent* ev, int32_t* data_len);
  bool Fail(int64_t at, const std::string& what);
  size_t ReadBytes(void* dst, size_t n);
  bool SeekTo(int64_t at);
  std::string path_;
  std::FILE* f_ = nullptr;
  const uint8_t* map_ = nullptr;  // the file, mapped read-only (none for a pipe)
  int64_t pos_ = 0;               // read position in map_
  int64_t offset_ = 0, size_ = -1, skipped_ = 0, damage_offset_ = -1;
  std::string damage_;
  std::vector<char> buf_;
};

/// How LcmLogWriter opens its file.
enum class LogOpen {
  kTruncate,  // create or replace (the outputs of replay and export)
  kNew,       // create; an existing non-empty file is never touched: FILE becomes FILE.1, .2, ...
              // (before the extension: site.lcmlog -> site.1.lcmlog); path() names the one used
  kAppend,    // go on after the last whole event of an existing file (a torn event at its end, from a
              // writer that was killed, is cut off); event numbers continue; create when absent
};

/// Writes events with the given timestamps and consecutive event numbers (from 0, or after the
/// last of an appended file), so the same events give the same file byte for byte.
///
/// The disk may refuse (full, gone): Write never throws for that. Events are buffered and written
/// whole with write(2) when Flush is called (the recorder does on a bounded interval) or the
/// buffer passes 1 MiB; a failed or short write is cut back to the last whole event (the file
/// always reads back cleanly), the bytes stay buffered and are retried at the next Flush; past
/// `max_buffer` bytes held, new events are dropped and counted. error() says why at once.
class LcmLogWriter {
 public:
  /// Throws std::runtime_error("cannot write PATH: reason") when the file cannot be opened.
  explicit LcmLogWriter(const std::string& path, LogOpen mode = LogOpen::kTruncate, size_t max_buffer = 64 << 20);
  ~LcmLogWriter();
  LcmLogWriter(const LcmLogWriter&) = delete;
  LcmLogWriter& operator=(const LcmLogWriter&) = delete;
  /// Throws std::invalid_argument for a channel name LCM's readers refuse; never for the disk.
  void Write(const std::string& channel, int64_t timestamp, const void* data, size_t size);
  /// Writes what is buffered. False when the disk refused (error() says why; retried later).
  bool Flush();
  /// Flushes and closes; throws std::runtime_error when anything was not written.
  void Close();

  const std::string& path() const { return path_; }
  int64_t events() const { return next_; }              // event number of the next event
  int64_t events_written() const { return written_events_; }  // on disk (this writer's)
  int64_t bytes_written() const { return committed_ - start_size_; }
  int64_t events_dropped() const { return dropped_events_; }  // buffer full while the disk refused
  int64_t write_errors() const { return write_errors_; }      // failed Flush calls
  size_t buffered_bytes() const { return buf_.size(); }
  /// The reason of the last failed write, "" once a Flush succeeds again.
  const std::string& error() const { return error_; }
  /// kAppend: the events found in the file before (0 otherwise); the bytes cut off its torn end.
  int64_t appended_after() const { return appended_after_; }
  int64_t torn_bytes_cut() const { return torn_cut_; }

 private:
  std::string path_;
  int fd_ = -1;
  size_t max_buffer_;
  std::vector<char> buf_;
  size_t buf_events_ = 0;
  int64_t next_ = 0, committed_ = 0, start_size_ = 0, written_events_ = 0;
  int64_t dropped_events_ = 0, write_errors_ = 0, appended_after_ = 0, torn_cut_ = 0;
  std::string error_;
};

/// The file kNew would write for `path`: path itself when absent or empty, else the first free
/// numbered name (site.lcmlog -> site.1.lcmlog, site.2.lcmlog, ...).
std::string NextFreeLogName(const std::string& path);

}  // namespace mocap::io
