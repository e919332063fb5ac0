#include "experiments/sweep/line_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace sg::sweep {
namespace {

std::string Tick(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), std::abs(v) >= 100 || v == std::round(v) ? "%.0f" : "%.3g", v);
  return buf;
}

// About five round steps covering [lo, hi].
std::vector<double> NiceTicks(double lo, double hi) {
  const double span = std::max(hi - lo, 1e-12);
  const double raw = span / 5, mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * span; t += step)
    ticks.push_back(std::abs(t) < 1e-9 * step ? 0.0 : t);
  return ticks;
}

}  // namespace

cv::Mat DrawLinePlot(const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<PlotSeries>& series,
                     bool log_x) {
  const int W = 720, H = 460, left = 80, right = 30, top = 50, bottom = 70;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  auto fx = [&](double x) { return log_x ? std::log10(std::max(x, 1e-300)) : x; };
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  std::vector<double> xs;
  for (const PlotSeries& s : series)
    for (size_t i = 0; i < s.x.size(); ++i) {
      const double e = i < s.error.size() ? s.error[i] : 0;
      x0 = std::min(x0, fx(s.x[i]));
      x1 = std::max(x1, fx(s.x[i]));
      y0 = std::min(y0, s.y[i] - e);
      y1 = std::max(y1, s.y[i] + e);
      xs.push_back(s.x[i]);
    }
  cv::putText(img, title, {left, 22}, font, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (xs.empty()) return img;
  if (x1 - x0 < 1e-12) {
    x0 -= 1;
    x1 += 1;
  }
  const double x_pad = (x1 - x0) * 0.05;  // keep the end points off the frame
  x0 -= x_pad;
  x1 += x_pad;
  const double pad = std::max((y1 - y0) * 0.1, 1e-6);
  y0 -= pad;
  y1 += pad;
  auto px = [&](double x) {
    return left + static_cast<int>((fx(x) - x0) / (x1 - x0) * (W - left - right));
  };
  auto py = [&](double y) {
    return H - bottom - static_cast<int>((y - y0) / (y1 - y0) * (H - top - bottom));
  };
  const cv::Scalar axis(60, 60, 60), grid(225, 225, 225);
  for (double t : NiceTicks(y0, y1)) {
    cv::line(img, {left, py(t)}, {W - right, py(t)}, grid, 1);
    cv::putText(img, Tick(t), {8, py(t) + 5}, font, 0.45, axis, 1, cv::LINE_AA);
  }
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  for (double x : xs) {
    cv::line(img, {px(x), H - bottom}, {px(x), H - bottom + 5}, axis, 1);
    cv::putText(img, Tick(x), {px(x) - 14, H - bottom + 22}, font, 0.45, axis, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {left, top}, {W - right, H - bottom}, axis, 1);
  cv::putText(img, x_label, {(W - left) / 2, H - 20}, font, 0.5, axis, 1, cv::LINE_AA);
  cv::putText(img, y_label, {left + 6, top - 6}, font, 0.45, axis, 1, cv::LINE_AA);
  int legend_y = top + 20;
  for (const PlotSeries& s : series) {
    std::vector<size_t> order(s.x.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s.x[a] < s.x[b]; });
    for (size_t k = 0; k < order.size(); ++k) {
      const size_t i = order[k];
      const cv::Point p(px(s.x[i]), py(s.y[i]));
      if (k > 0)
        cv::line(img, {px(s.x[order[k - 1]]), py(s.y[order[k - 1]])}, p, s.color, 2, cv::LINE_AA);
      cv::circle(img, p, 4, s.color, cv::FILLED, cv::LINE_AA);
      if (i < s.error.size() && s.error[i] > 0)
        cv::line(img, {p.x, py(s.y[i] - s.error[i])}, {p.x, py(s.y[i] + s.error[i])}, s.color, 1,
                 cv::LINE_AA);
    }
    cv::line(img, {W - right - 170, legend_y - 4}, {W - right - 145, legend_y - 4}, s.color, 2,
             cv::LINE_AA);
    cv::putText(img, s.name, {W - right - 138, legend_y}, font, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    legend_y += 20;
  }
  return img;
}

}  // namespace sg::sweep
