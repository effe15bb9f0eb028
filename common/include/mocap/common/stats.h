#pragma once
// Order statistics of a sample (pure, header-only): the one percentile every tool and benchmark
// uses.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace mocap {

/// The q-quantile (q in [0, 1]) by nearest rank: the sorted sample's element at round(q (n - 1)).
/// NaN for an empty sample.
inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

/// The q-quantile (q in [0, 1]) interpolated linearly between the two nearest ranks. NaN for an
/// empty sample.
inline double InterpolatedPercentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double x = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(x));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (x - static_cast<double>(i)) * (v[j] - v[i]);
}

}  // namespace mocap
