#include "mocap/render/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace mocap::render {
namespace {

// A "nice" tick step (1, 2 or 5 times a power of ten) giving about n ticks over the span.
double NiceStep(double span, int n) {
  const double raw = span / std::max(1, n);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", std::fabs(v) < 1e-12 ? 0.0 : v);
  return b;
}

}  // namespace

cv::Mat PlotSeries(const std::vector<Series>& series, const PlotOptions& o, int width, int height) {
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double x0 = o.x_min, x1 = o.x_max, y0 = o.y_min, y1 = o.y_max;
  const bool fit_x = !(x1 > x0), fit_y = !(y1 > y0);
  if (fit_x) { x0 = INFINITY; x1 = -INFINITY; }
  if (fit_y) { y0 = INFINITY; y1 = -INFINITY; }
  for (const auto& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (fit_x) { x0 = std::min(x0, s.x[i]); x1 = std::max(x1, s.x[i]); }
      if (fit_y) { y0 = std::min(y0, s.y[i]); y1 = std::max(y1, s.y[i]); }
    }
  if (!(x1 > x0)) { x0 = 0; x1 = 1; }
  if (!(y1 > y0)) { y0 = std::isfinite(y0) ? y0 - 1 : 0; y1 = y0 + 2; }
  const int L = 58, R = 12, T = o.title.empty() ? 12 : 28, B = o.x_label.empty() ? 26 : 40;
  const int pw = width - L - R, ph = height - T - B;
  auto X = [&](double x) { return L + (x - x0) / (x1 - x0) * pw; };
  auto Y = [&](double y) { return T + ph - (y - y0) / (y1 - y0) * ph; };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  for (const auto& [a, b] : o.shaded_x)
    cv::rectangle(img, cv::Point(static_cast<int>(X(std::max(a, x0))), T),
                  cv::Point(static_cast<int>(X(std::min(b, x1))), T + ph), cv::Scalar(238, 238, 238), cv::FILLED);
  // Grid and ticks.
  const double xs = NiceStep(x1 - x0, 8), ys = NiceStep(y1 - y0, 6);
  // Counted (at most 100 lines): far from zero x += xs may not change x.
  for (int i = 0; i < 100; ++i) {
    const double x = std::ceil(x0 / xs) * xs + i * xs;
    if (!(x <= x1 + 1e-9 * xs)) break;
    const int px = static_cast<int>(std::lround(X(x)));
    cv::line(img, {px, T}, {px, T + ph}, cv::Scalar(215, 215, 215), 1);
    cv::putText(img, Num(x), {px - 10, T + ph + 14}, font, 0.38, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  for (int i = 0; i < 100; ++i) {
    const double y = std::ceil(y0 / ys) * ys + i * ys;
    if (!(y <= y1 + 1e-9 * ys)) break;
    const int py = static_cast<int>(std::lround(Y(y)));
    cv::line(img, {L, py}, {L + pw, py}, cv::Scalar(215, 215, 215), 1);
    cv::putText(img, Num(y), {4, py + 4}, font, 0.38, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  cv::rectangle(img, cv::Point(L, T), cv::Point(L + pw, T + ph), cv::Scalar(0, 0, 0), 1);
  // Data, clipped to the plot box.
  cv::Mat roi = img(cv::Rect(L, T, pw + 1, ph + 1));
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    auto flush = [&] {
      if (pts.size() > 1) cv::polylines(roi, pts, false, s.color, s.thickness, cv::LINE_AA);
      pts.clear();
    };
    // Decimate to about 2 points per pixel column (min/max kept) so long series stay light.
    const size_t n = std::min(s.x.size(), s.y.size());
    const size_t step = std::max<size_t>(1, n / (2 * static_cast<size_t>(pw) + 1));
    for (size_t i = 0; i < n; i += step) {
      double lo = INFINITY, hi = -INFINITY;
      bool gap = false;
      for (size_t j = i; j < std::min(n, i + step); ++j) {
        if (!std::isfinite(s.y[j])) { gap = true; continue; }
        lo = std::min(lo, s.y[j]);
        hi = std::max(hi, s.y[j]);
      }
      if (gap && !std::isfinite(lo)) { flush(); continue; }
      const int px = static_cast<int>(std::lround(X(s.x[i]))) - L;
      auto clampy = [&](double y) { return static_cast<int>(std::lround(std::clamp(Y(y), T - 2.0, T + ph + 2.0))) - T; };
      pts.emplace_back(px, clampy(lo));
      if (hi != lo) pts.emplace_back(px, clampy(hi));
    }
    flush();
  }
  if (!o.title.empty()) cv::putText(img, o.title, {L, 18}, font, 0.48, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (!o.x_label.empty())
    cv::putText(img, o.x_label, {L + pw / 2 - 30, height - 8}, font, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (!o.y_label.empty())
    cv::putText(img, o.y_label, {L + 4, T + 14}, font, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Legend, top right.
  int ly = T + 14;
  for (const auto& s : series) {
    if (s.label.empty()) continue;
    int base = 0;
    const cv::Size sz = cv::getTextSize(s.label, font, 0.4, 1, &base);
    const int lx = L + pw - sz.width - 26;
    cv::line(img, {lx, ly - 4}, {lx + 16, ly - 4}, s.color, 2);
    cv::putText(img, s.label, {lx + 20, ly}, font, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    ly += 15;
  }
  return img;
}

cv::Mat Tile(const std::vector<cv::Mat>& panels, int columns) {
  if (panels.empty()) return {};
  const int w = panels[0].cols, h = panels[0].rows;
  const int rows = (static_cast<int>(panels.size()) + columns - 1) / columns;
  cv::Mat out(rows * h, columns * w, panels[0].type(), cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < panels.size(); ++i)
    panels[i].copyTo(out(cv::Rect(static_cast<int>(i % columns) * w, static_cast<int>(i / columns) * h, w, h)));
  return out;
}

}  // namespace mocap::render
