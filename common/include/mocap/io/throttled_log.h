#pragma once
// A throttled log to stderr for the daemons: at most one line per key per second, with the count of
// the lines suppressed since the last one.
#include <cstdint>
#include <map>
#include <string>

namespace mocap::io {

class ThrottledLog {
 public:
  explicit ThrottledLog(std::string program) : program_(std::move(program)) {}
  void Warn(const std::string& key, const std::string& msg);
  /// Unthrottled.
  void Info(const std::string& msg);

 private:
  struct Entry {
    int64_t t = -10000000;
    long suppressed = 0;
  };
  std::string program_;
  std::map<std::string, Entry> last_;
};

}  // namespace mocap::io
