#include "mocap/common/key_value.h"

#include "mocap/common/number.h"

#include <cctype>
#include <charconv>
#include <stdexcept>

namespace mocap {
namespace {
std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}
}  // namespace

std::vector<KeyValue> ParseKeyValues(std::string_view text, const std::string& source) {
  std::vector<KeyValue> out;
  int n = 0;
  while (!text.empty()) {
    const size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text.remove_prefix(nl == std::string_view::npos ? text.size() : nl + 1);
    ++n;
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    line = Trim(line);
    if (line.empty()) continue;
    const size_t eq = line.find('=');
    const std::string where = source + ":" + std::to_string(n);
    if (eq == std::string_view::npos || Trim(line.substr(0, eq)).empty())
      throw std::invalid_argument(where + ": expected 'key = value', got '" + std::string(line) + "'");
    out.push_back({std::string(Trim(line.substr(0, eq))), std::string(Trim(line.substr(eq + 1))), where});
  }
  return out;
}

double ParseDouble(const std::string& v, const std::string& what) { return NumberOrThrow(v, what); }

long ParseLong(const std::string& v, const std::string& what) { return IntegerOrThrow<long>(v, what); }

bool ParseBool(const std::string& v, const std::string& what) {
  if (v == "true" || v == "1" || v == "yes" || v == "on") return true;
  if (v == "false" || v == "0" || v == "no" || v == "off") return false;
  throw std::invalid_argument(what + ": '" + v + "' is not true/false");
}

}  // namespace mocap
