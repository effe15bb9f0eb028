#pragma once
// Order statistics of a sample (pure, header-only): the one percentile every tool and benchmark
// uses.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "mocap/common/quat.h"

namespace mocap {

/// A path's second difference at three instants (t0 < t1 < t2), generalised to uneven spacing:
/// twice the middle point's offset from the straight line between its neighbours at its instant,
/// p0 - 2 p1 + p2 when evenly spaced. What is not motion, however the instants fall (a skipped
/// posture would otherwise read as v dt of jitter). Zero if the instants do not increase.
inline Vec3 SecondDifference(double t0, Vec3 p0, double t1, Vec3 p1, double t2, Vec3 p2) {
  if (!(t2 > t0) || !(t1 >= t0) || !(t2 >= t1)) return {};
  const double a = (t1 - t0) / (t2 - t0);
  return -2.0 * (p1 - ((1.0 - a) * p0 + a * p2));
}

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
