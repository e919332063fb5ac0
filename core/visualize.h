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
// A feature field shown as colour: its first three principal directions (fitted once over the
// pixels of several maps, so that colours agree across views) mapped to RGB. Features are
// L2-normalised per pixel first, as the contrastive losses see them.
struct FeaturePca {
  int dim = 0;
  std::vector<float> mean, basis;  // dim, and dim x 3 (column-major: one direction per column)
  float lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};  // 1st and 99th percentiles per direction
};
// maps: planar dim x plane float maps; pixels with an alpha below 0.5 (when alphas are given) are
// left out of the fit.
FeaturePca FitFeaturePca(const std::vector<const float*>& maps, int dim, int plane,
                         const std::vector<const float*>& alphas = {});
cv::Mat ColorizeFeatures(const FeaturePca& pca, const float* map, int height, int width);

// Tiles equally sized CV_32FC3 images into rows of `columns`, with a thin white gutter.
cv::Mat TileImages(const std::vector<cv::Mat>& images, int columns);

}  // namespace sg
