#pragma once
// The one number parser of the tree (pure). Every flag, configuration value, CSV field, NMEA field,
// calibration matrix and BVH token is read through it, so "what is a number" has one answer:
// the whole text, C locale, an optional leading '+', decimal or exponent notation; no spaces, no
// hex, and (unless asked) no inf or nan. Integers are range-checked against their type.
#include <charconv>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

namespace mocap {

enum class NonFinite { kRefuse, kAccept };

/// True and *v set when `s` is a number as above; false otherwise (*v unspecified).
bool ParseNumber(std::string_view s, double* v, NonFinite nonfinite = NonFinite::kRefuse);

/// True when `s` is a whole decimal integer (optional sign) that fits T.
template <class T>
bool ParseInteger(std::string_view s, T* v) {
  static_assert(std::is_integral_v<T>, "ParseInteger wants an integer type");
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty() || s.front() == '+') return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// The throwing forms used for flags and configuration keys: the message names `what`
/// ("--rate", "daemon.conf:3: rate_hz") and quotes at most 64 characters of the text.
/// Throws E (std::invalid_argument by default).
std::string NotANumberMessage(std::string_view s, const std::string& what, const char* kind);

template <class E = std::invalid_argument>
double NumberOrThrow(std::string_view s, const std::string& what) {
  double v = 0;
  if (!ParseNumber(s, &v)) throw E(NotANumberMessage(s, what, "a finite number"));
  return v;
}

template <class T, class E = std::invalid_argument>
T IntegerOrThrow(std::string_view s, const std::string& what) {
  T v{};
  if (!ParseInteger(s, &v)) {
    const std::string kind = "an integer in " + std::to_string(std::numeric_limits<T>::min()) + ".." +
                             std::to_string(std::numeric_limits<T>::max());
    throw E(NotANumberMessage(s, what, kind.c_str()));
  }
  return v;
}

}  // namespace mocap
