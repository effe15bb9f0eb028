#include "mocap/common/number.h"

#include <cmath>
#include <stdexcept>

namespace mocap {

bool ParseNumber(std::string_view s, double* v, NonFinite nonfinite) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty() || s.front() == '+') return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v, std::chars_format::general);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  return nonfinite == NonFinite::kAccept || std::isfinite(*v);
}

std::string NotANumberMessage(std::string_view s, const std::string& what, const char* kind) {
  std::string shown(s.substr(0, 64));
  if (s.size() > 64) shown += "...";
  return what + ": '" + shown + "' is not " + kind;
}

}  // namespace mocap
