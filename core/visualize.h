// Pictures people look at: id maps in distinct colours, overlays, and image grids.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace sg {

// A distinct, stable colour per id (golden-ratio hues); negative ids are black.
cv::Vec3f IdColor(int id);
// CV_32S ids -> CV_32FC3 RGB.
cv::Mat ColorizeIds(const cv::Mat& ids);
// Blends `color` into `rgb` where `mask` is non-zero.
cv::Mat OverlayMask(const cv::Mat& rgb, const cv::Mat& mask, const cv::Vec3f& color,
                    float opacity = 0.55f);
// Tiles equally sized CV_32FC3 images into rows of `columns`, with a thin white gutter.
cv::Mat TileImages(const std::vector<cv::Mat>& images, int columns);

}  // namespace sg
