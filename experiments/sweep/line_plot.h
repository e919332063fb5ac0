// A small line chart as a PNG (OpenCV drawing): one or more series of (x, y, error) points, axes
// with ticks, and a legend. For the tables' "metric against a parameter" plots.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace sg::sweep {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y, error;  // error: half-height of the bar; empty for none
  cv::Scalar color;                 // RGB, 0-255 (the image is RGB, as WritePng takes it)
};

cv::Mat DrawLinePlot(const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<PlotSeries>& series, bool log_x);

}  // namespace sg::sweep
