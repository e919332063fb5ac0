#include "core/io/image.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"

namespace sg {
namespace {

cv::Mat Decode(const std::filesystem::path& path) {
  const std::string bytes = ReadFileBytes(path);
  if (bytes.empty()) throw Error(path, "is an empty file (0 bytes), not an image");
  const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
  constexpr const char* kUndecodable =
      "cannot decode image (corrupt, truncated or not a PNG/JPEG/TIFF file)";
  cv::Mat image;
  try {
    image = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {  // its text is OpenCV's internals, not the user's problem
    throw Error(path, kUndecodable);
  }
  if (image.empty()) throw Error(path, kUndecodable);
  return image;
}

}  // namespace

RgbImage ReadRgbImage(const std::filesystem::path& path, const Eigen::Vector3f& background) {
  cv::Mat raw = Decode(path);
  double scale = 1.0;
  if (raw.depth() == CV_8U)
    scale = 1.0 / 255.0;
  else if (raw.depth() == CV_16U)
    scale = 1.0 / 65535.0;
  else
    throw Error(path, "unsupported pixel depth (expected 8- or 16-bit)");
  cv::Mat f;
  raw.convertTo(f, CV_32F, scale);
  RgbImage out;
  switch (f.channels()) {
    case 1:
      cv::cvtColor(f, out.rgb, cv::COLOR_GRAY2RGB);
      break;
    case 3:
      cv::cvtColor(f, out.rgb, cv::COLOR_BGR2RGB);
      break;
    case 4: {
      std::vector<cv::Mat> ch;
      cv::split(f, ch);  // B, G, R, A
      out.alpha = ch[3];
      std::vector<cv::Mat> rgb(3);
      for (int c = 0; c < 3; ++c)
        rgb[c] = ch[2 - c].mul(out.alpha) + (1.0f - out.alpha) * background[c];
      cv::merge(rgb, out.rgb);
      break;
    }
    default:
      throw Error(path, "unsupported channel count " + std::to_string(f.channels()));
  }
  return out;
}

cv::Mat ReadLabelImage(const std::filesystem::path& path) {
  cv::Mat raw = Decode(path);
  if (raw.channels() != 1)
    throw Error(path, "expected a single-channel label image, found " +
                          std::to_string(raw.channels()) + " channels");
  if (raw.depth() != CV_8U && raw.depth() != CV_16U)
    throw Error(path, "expected an 8- or 16-bit label image");
  cv::Mat labels;
  raw.convertTo(labels, CV_32S);
  return labels;
}

namespace {

void EncodeAndWrite(const std::filesystem::path& path, const cv::Mat& image, bool jpeg) {
  if (image.empty()) throw Error(path, "refusing to write an empty image");
  const std::string format = jpeg ? "JPEG" : "PNG";
  cv::Mat out;
  const int depth = image.depth(), channels = image.channels();
  if (depth == CV_32F) {
    cv::Mat clamped = cv::min(cv::max(image, 0.0), 1.0);
    clamped.convertTo(out, CV_8U, 255.0, 0.0);
  } else if (depth == CV_32S) {
    double lo, hi;
    cv::minMaxLoc(image, &lo, &hi);
    if (channels != 1 || lo < 0 || hi > 65535)
      throw Error(path, "label image values must be single-channel in [0, 65535]");
    image.convertTo(out, hi > 255 ? CV_16U : CV_8U);
  } else if (depth == CV_8U || depth == CV_16U) {
    out = image;
  } else {
    throw Error(path, "unsupported image type for " + format);
  }
  if (jpeg && (out.depth() != CV_8U || out.channels() == 4))
    throw Error(path, "JPEG holds 8-bit grey or RGB images only");
  if (out.channels() == 3)
    cv::cvtColor(out, out, cv::COLOR_RGB2BGR);
  else if (out.channels() == 4)
    cv::cvtColor(out, out, cv::COLOR_RGBA2BGRA);
  else if (out.channels() != 1)
    throw Error(path, "unsupported channel count for " + format);
  std::vector<uint8_t> encoded;
  // Quality 95: close to what capture pipelines store, artefacts below the photometric loss's
  // noise.
  const std::vector<int> params =
      jpeg ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, 95} : std::vector<int>{};
  if (!cv::imencode(jpeg ? ".jpg" : ".png", out, encoded, params))
    throw Error(path, "image encoding failed");
  WriteFileAtomic(path,
                  std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size()));
}

}  // namespace

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  EncodeAndWrite(path, image, false);
}

void WriteImage(const std::filesystem::path& path, const cv::Mat& image) {
  const std::string ext = path.extension().string();
  const bool jpeg = ext == ".jpg" || ext == ".jpeg";
  if (!jpeg && ext != ".png") throw Error(path, "unsupported image extension (use .png or .jpg)");
  EncodeAndWrite(path, image, jpeg);
}

std::vector<float> PlanarFromImage(const cv::Mat& rgb) {
  if (rgb.type() != CV_32FC3) throw Error("PlanarFromImage", "expects a CV_32FC3 image");
  std::vector<float> out(size_t(3) * rgb.rows * rgb.cols);
  const size_t plane = size_t(rgb.rows) * rgb.cols;
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      const cv::Vec3f& p = rgb.at<cv::Vec3f>(y, x);
      for (int c = 0; c < 3; ++c) out[c * plane + size_t(y) * rgb.cols + x] = p[c];
    }
  return out;
}

cv::Mat ImageFromPlanar(const float* planar, int height, int width) {
  cv::Mat out(height, width, CV_32FC3);
  const size_t plane = size_t(height) * width;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c)
        out.at<cv::Vec3f>(y, x)[c] = planar[c * plane + size_t(y) * width + x];
  return out;
}

}  // namespace sg
