#pragma once
// "key = value" configuration text (pure): one pair per line, '#' starts a comment, blank lines
// ignored. Used by every daemon's config file.
#include <string>
#include <string_view>
#include <vector>

namespace mocap {

struct KeyValue {
  std::string key, value;
  std::string where;  // "file:line", for error messages
};

/// Throws std::invalid_argument("file:line: expected 'key = value'") on a malformed line.
std::vector<KeyValue> ParseKeyValues(std::string_view text, const std::string& source);

/// Value parsers that throw std::invalid_argument naming `what` (e.g. "daemon.conf:3: rate_hz").
double ParseDouble(const std::string& value, const std::string& what);
long ParseLong(const std::string& value, const std::string& what);
bool ParseBool(const std::string& value, const std::string& what);

}  // namespace mocap
