#include "mocap/common/csv.h"
#include "mocap/common/number.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace mocap::csv {

std::vector<std::string_view> Split(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t c = line.find(',', start);
    if (c == std::string_view::npos) {
      out.push_back(line.substr(start));
      break;
    }
    out.push_back(line.substr(start, c - start));
    start = c + 1;
  }
  return out;
}

namespace {
std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}
}  // namespace

bool ParseNumbers(std::string_view line, int n, double* out, std::string* error) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  int i = 0;
  size_t start = 0;
  while (true) {
    const size_t c = line.find(',', start);
    std::string_view f = Trim(line.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
    if (i < n) {
      if (!ParseNumber(f, &out[i], NonFinite::kAccept)) {
        if (error)
          *error = "field " + std::to_string(i + 1) + " '" + std::string(f.substr(0, 32)) + "' is not a number";
        return false;
      }
    }
    ++i;
    if (c == std::string_view::npos) break;
    start = c + 1;
  }
  if (i != n) {
    if (error) *error = "expected " + std::to_string(n) + " fields, got " + std::to_string(i);
    return false;
  }
  return true;
}

std::vector<int> HeaderIndex(std::string_view header, const std::vector<std::string>& wanted) {
  const auto fields = Split(header);
  std::vector<int> idx(wanted.size(), -1);
  for (size_t w = 0; w < wanted.size(); ++w)
    for (size_t f = 0; f < fields.size(); ++f)
      if (Trim(fields[f]) == wanted[w]) {
        idx[w] = static_cast<int>(f);
        break;
      }
  return idx;
}

std::string FormatDouble(double v, int significant) {
  if (std::isnan(v)) return "nan";
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, significant);
  return std::string(buf, r.ptr);
}

}  // namespace mocap::csv
