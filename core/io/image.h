// PNG/JPEG images as OpenCV matrices. Colour images are CV_32FC3 in RGB order with values in [0,
// 1]; alpha, when present, is composited onto a background colour.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

namespace sg {

struct RgbImage {
  cv::Mat rgb;    // CV_32FC3, RGB, [0, 1]
  cv::Mat alpha;  // CV_32FC1 in [0, 1], or empty when the file has no alpha channel
};

// Reads an 8- or 16-bit grey, RGB or RGBA image; RGBA is composited onto `background`.
RgbImage ReadRgbImage(const std::filesystem::path& path,
                      const Eigen::Vector3f& background = Eigen::Vector3f(1, 1, 1));

// Reads a single-channel 8- or 16-bit PNG as CV_32S (labels, ids).
cv::Mat ReadLabelImage(const std::filesystem::path& path);

// CV_32FC3 RGB <-> planar float (3 x H x W, each channel a row-major plane), the layout the
// rasterizer renders and the image losses read.
std::vector<float> PlanarFromImage(const cv::Mat& rgb);
cv::Mat ImageFromPlanar(const float* planar, int height, int width);

// Writes a PNG atomically. Accepts CV_8U/CV_16U with 1, 3 or 4 channels (3 and 4 taken as RGB(A)),
// CV_32FC1 and CV_32FC3 in [0, 1] (RGB), and CV_32S labels in [0, 65535] (written as 16-bit).
void WritePng(const std::filesystem::path& path, const cv::Mat& image);
// PNG or JPEG (quality 95, 8-bit grey or RGB only) by the file's extension.
void WriteImage(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace sg
