#pragma once
// CSV field parsing (pure). Numbers use the C locale; "nan", "NaN", "inf" are accepted.
#include <string>
#include <string_view>
#include <vector>

namespace mocap::csv {

/// Splits a line at commas (no quoting; our formats have none). A trailing '\r' is dropped.
std::vector<std::string_view> Split(std::string_view line);

/// Parses exactly n comma-separated numbers into out[0..n). On failure returns false and sets *error
/// to what is wrong ("expected 10 fields, got 9", "field 3 'x1' is not a number").
bool ParseNumbers(std::string_view line, int n, double* out, std::string* error);

/// Index of each wanted column name in a header line, or -1 when missing.
std::vector<int> HeaderIndex(std::string_view header, const std::vector<std::string>& wanted);

/// Shortest text that reads back as the same double (%.17g would always do; this is shorter).
std::string FormatDouble(double v, int significant = 10);

}  // namespace mocap::csv
