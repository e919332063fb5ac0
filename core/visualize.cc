#include "core/visualize.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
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
    case 0:
      r = c, g = x;
      break;
    case 1:
      r = x, g = c;
      break;
    case 2:
      g = c, b = x;
      break;
    case 3:
      g = x, b = c;
      break;
    case 4:
      r = x, b = c;
      break;
    default:
      r = c, b = x;
      break;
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

namespace {

void NormalisedPixel(const float* map, int dim, size_t plane, size_t p, float* out) {
  double n2 = 0;
  for (int c = 0; c < dim; ++c) n2 += double(map[c * plane + p]) * map[c * plane + p];
  const float inv = static_cast<float>(1.0 / std::sqrt(n2 + 1e-12));
  for (int c = 0; c < dim; ++c) out[c] = map[c * plane + p] * inv;
}

}  // namespace

FeaturePca FitFeaturePca(const std::vector<const float*>& maps, int dim, int plane,
                         const std::vector<const float*>& alphas) {
  FeaturePca pca;
  pca.dim = dim;
  std::vector<float> rows;
  std::vector<float> x(static_cast<size_t>(dim));
  for (size_t m = 0; m < maps.size(); ++m)
    for (int p = 0; p < plane; p += 3) {  // every third pixel is plenty for a 3-d fit
      if (m < alphas.size() && alphas[m] && alphas[m][p] < 0.5f) continue;
      NormalisedPixel(maps[m], dim, size_t(plane), size_t(p), x.data());
      rows.insert(rows.end(), x.begin(), x.end());
    }
  const int n = static_cast<int>(rows.size() / std::max(dim, 1));
  pca.mean.assign(dim, 0.0f);
  pca.basis.assign(size_t(dim) * 3, 0.0f);
  if (n < 2) return pca;
  Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> X(
      rows.data(), n, dim);
  const Eigen::RowVectorXf mean = X.colwise().mean();
  const Eigen::MatrixXf centred = X.rowwise() - mean;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXf> eig(centred.transpose() * centred /
                                                           float(n));
  for (int c = 0; c < dim; ++c) pca.mean[c] = mean[c];
  for (int k = 0; k < std::min(3, dim); ++k)
    for (int c = 0; c < dim; ++c)
      pca.basis[size_t(k) * dim + c] = eig.eigenvectors()(c, dim - 1 - k);
  for (int k = 0; k < 3; ++k) {
    std::vector<float> v(n);
    for (int i = 0; i < n; ++i) {
      float s = 0;
      for (int c = 0; c < dim; ++c) s += (X(i, c) - mean[c]) * pca.basis[size_t(k) * dim + c];
      v[i] = s;
    }
    std::sort(v.begin(), v.end());
    pca.lo[k] = v[n / 100];
    pca.hi[k] = std::max(v[n - 1 - n / 100], pca.lo[k] + 1e-6f);
  }
  return pca;
}

cv::Mat ColorizeFeatures(const FeaturePca& pca, const float* map, int height, int width) {
  cv::Mat out(height, width, CV_32FC3);
  const size_t plane = size_t(height) * width;
  std::vector<float> x(static_cast<size_t>(pca.dim));
  for (int y = 0; y < height; ++y)
    for (int xx = 0; xx < width; ++xx) {
      NormalisedPixel(map, pca.dim, plane, size_t(y) * width + xx, x.data());
      cv::Vec3f& rgb = out.at<cv::Vec3f>(y, xx);
      for (int k = 0; k < 3; ++k) {
        float s = 0;
        for (int c = 0; c < pca.dim; ++c)
          s += (x[c] - pca.mean[c]) * pca.basis[size_t(k) * pca.dim + c];
        rgb[k] = std::clamp((s - pca.lo[k]) / (pca.hi[k] - pca.lo[k]), 0.0f, 1.0f);
      }
    }
  return out;
}

}  // namespace sg
