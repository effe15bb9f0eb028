#pragma once
// Line plots drawn into a cv::Mat (pure drawing; the caller writes the image).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace mocap::render {

struct Series {
  std::vector<double> x, y;  // NaN y values break the line
  cv::Scalar color{0, 0, 0};  // BGR
  std::string label;
  int thickness = 1;  // pixels
};

struct PlotOptions {
  std::string title, x_label, y_label;
  double y_min = 0, y_max = -1;  // y_max < y_min: fit to the data
  double x_min = 0, x_max = -1;  // x_max < x_min: fit to the data
  std::vector<std::pair<double, double>> shaded_x;  // x intervals shaded grey (e.g. evaluated spans)
};

/// A plot of the series, width x height pixels, white background, axes, ticks, grid, legend.
cv::Mat PlotSeries(const std::vector<Series>& series, const PlotOptions& options, int width, int height);

/// Tiles images (all the same size) into a grid with `columns` columns.
cv::Mat Tile(const std::vector<cv::Mat>& panels, int columns);

}  // namespace mocap::render
