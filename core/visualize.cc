#include "core/visualize.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace sg {

cv::Vec3f IdColor(int id) {
  if (id < 0) return {0, 0, 0};
  const double h = std::fmod(0.13 + id * 0.6180339887498949, 1.0) * 6.0;
  const double s = 0.55 + 0.35 * ((id * 7) % 3) / 2.0, v = 0.95 - 0.25 * ((id * 5) % 2);
  const double c = v * s, x = c * (1 - std::abs(std::fmod(h, 2.0) - 1)), m = v - c;
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0: r = c, g = x; break;
    case 1: r = x, g = c; break;
    case 2: g = c, b = x; break;
    case 3: g = x, b = c; break;
    case 4: r = x, b = c; break;
    default: r = c, b = x; break;
  }
  return {static_cast<float>(r + m), static_cast<float>(g + m), static_cast<float>(b + m)};
}

cv::Mat ColorizeIds(const cv::Mat& ids) {
  CV_Assert(ids.type() == CV_32S);
  cv::Mat out(ids.size(), CV_32FC3);
  for (int y = 0; y < ids.rows; ++y)
    for (int x = 0; x < ids.cols; ++x) out.at<cv::Vec3f>(y, x) = IdColor(ids.at<int>(y, x));
  return out;
}

cv::Mat OverlayMask(const cv::Mat& rgb, const cv::Mat& mask, const cv::Vec3f& color,
                    float opacity) {
  cv::Mat out = rgb.clone();
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x)
      if (mask.at<uint8_t>(y, x))
        out.at<cv::Vec3f>(y, x) = (1 - opacity) * rgb.at<cv::Vec3f>(y, x) + opacity * color;
  return out;
}

cv::Mat TileImages(const std::vector<cv::Mat>& images, int columns) {
  if (images.empty()) throw Error("TileImages", "no images");
  const int w = images[0].cols, h = images[0].rows, gap = 2;
  const int cols = std::min<int>(columns, static_cast<int>(images.size()));
  const int rows = (static_cast<int>(images.size()) + cols - 1) / cols;
  cv::Mat out(rows * (h + gap) - gap, cols * (w + gap) - gap, CV_32FC3, cv::Scalar(1, 1, 1));
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].size() != images[0].size() || images[i].type() != CV_32FC3)
      throw Error("TileImages", "images must be CV_32FC3 of one size");
    const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
    images[i].copyTo(out(cv::Rect(c * (w + gap), r * (h + gap), w, h)));
  }
  return out;
}

}  // namespace sg
