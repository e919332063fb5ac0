#include "core/io/langsplat.h"

#include <glog/logging.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/npy.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

const char* const kLevelNames[kMaskLevels] = {"default", "s", "m", "l"};
// Rows whose norm is further than this from 1 are renormalised on read.
constexpr double kNormTolerance = 1e-2;
// A row shorter than this is treated as zero: normalising it would only amplify noise.
constexpr double kMinNorm = 1e-6;
// Largest id float32 stores exactly (2^24); the writer refuses more rows than that.
constexpr int64_t kMaxFloatExactId = int64_t{1} << 24;

std::string LevelName(int level) {
  return "level " + std::to_string(level) + " (" + kLevelNames[level] + ")";
}

// Shortest faithful text of a value read from a file (std::to_string pads to six decimals).
std::string Number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", v);
  return buffer;
}

std::string Pixel(int x, int y) {
  return "pixel (x=" + std::to_string(x) + ", y=" + std::to_string(y) + ")";
}

fs::path SegPath(const fs::path& dir, const std::string& stem) { return dir / (stem + "_s.npy"); }
fs::path FeaturePath(const fs::path& dir, const std::string& stem) {
  return dir / (stem + "_f.npy");
}

// Scans the four id maps (CV_32S), checks every id is in [-1, num_rows), that the ids of each level
// come after those of the previous levels, and that the last id is num_rows - 1 (LangSplat writes
// exactly one feature row per mask). Fills the row range of each level.
void ComputeLevelLayout(const std::array<cv::Mat, kMaskLevels>& levels, int64_t num_rows,
                        const std::string& where, std::array<int, kMaskLevels>* begin,
                        std::array<int, kMaskLevels>* count) {
  int64_t previous_max = -1;  // largest id of the levels scanned so far
  for (int j = 0; j < kMaskLevels; ++j) {
    const cv::Mat& ids = levels[j];
    int64_t lo = std::numeric_limits<int64_t>::max(), hi = -1;
    int lo_x = 0, lo_y = 0;
    for (int y = 0; y < ids.rows; ++y) {
      const int32_t* row = ids.ptr<int32_t>(y);
      for (int x = 0; x < ids.cols; ++x) {
        const int64_t id = row[x];
        if (id == -1) continue;
        if (id < -1 || id >= num_rows)
          throw Error(where, LevelName(j) + " " + Pixel(x, y) + " holds id " + std::to_string(id) +
                                 ", outside [-1, " + std::to_string(num_rows) + ") (the feature " +
                                 "matrix has " + std::to_string(num_rows) + " rows)");
        if (id < lo) {
          lo = id;
          lo_x = x;
          lo_y = y;
        }
        if (id > hi) hi = id;
      }
    }
    (*begin)[j] = static_cast<int>(previous_max + 1);
    if (hi < 0) {  // no mask at this level
      (*count)[j] = 0;
      continue;
    }
    if (lo <= previous_max)
      throw Error(where, LevelName(j) + " " + Pixel(lo_x, lo_y) + " holds id " +
                             std::to_string(lo) + ", but the ids of a level must come after " +
                             "those of the previous levels (largest so far " +
                             std::to_string(previous_max) + ")");
    (*count)[j] = static_cast<int>(hi + 1 - (previous_max + 1));
    previous_max = hi;
  }
  if (previous_max + 1 != num_rows)
    throw Error(where, "the feature matrix has " + std::to_string(num_rows) +
                           " rows but the largest mask id is " + std::to_string(previous_max) +
                           " (expected " + std::to_string(previous_max + 1) +
                           " rows, one per mask)");
}

// Checks that every row is finite and non-zero. With `renormalise`, rows whose norm is off 1 by
// more than kNormTolerance are scaled to unit length; returns how many were.
int CheckFeatureRows(FeatureMatrix* features, const std::string& where, bool renormalise) {
  int renormalised = 0;
  for (Eigen::Index r = 0; r < features->rows(); ++r) {
    double squared = 0.0;
    for (Eigen::Index c = 0; c < features->cols(); ++c) {
      const float v = (*features)(r, c);
      if (!std::isfinite(v))
        throw Error(where, "feature row " + std::to_string(r) + " column " + std::to_string(c) +
                               " is not finite");
      squared += static_cast<double>(v) * v;
    }
    const double norm = std::sqrt(squared);
    if (norm < kMinNorm)
      throw Error(where, "feature row " + std::to_string(r) + " is zero (norm " +
                             std::to_string(norm) + ")");
    if (renormalise && std::abs(norm - 1.0) > kNormTolerance) {
      for (Eigen::Index c = 0; c < features->cols(); ++c)
        (*features)(r, c) = static_cast<float>((*features)(r, c) / norm);
      ++renormalised;
    }
  }
  return renormalised;
}

// Converts the (4, H, W) id array to four CV_32S maps; every value must be an integer in
// [-1, num_rows), checked before any cast.
std::array<cv::Mat, kMaskLevels> ToIdMaps(const NpyArray& seg, int64_t num_rows,
                                          const std::string& where) {
  const int height = static_cast<int>(seg.shape[1]), width = static_cast<int>(seg.shape[2]);
  const bool is_float = seg.dtype == NpyDType::kFloat32 || seg.dtype == NpyDType::kFloat16;
  std::vector<float> as_float;
  std::vector<int64_t> as_int;
  if (is_float)
    as_float = seg.ToFloat();
  else
    as_int = seg.ToInt64();
  std::array<cv::Mat, kMaskLevels> levels;
  size_t i = 0;
  for (int j = 0; j < kMaskLevels; ++j) {
    levels[j].create(height, width, CV_32S);
    for (int y = 0; y < height; ++y) {
      int32_t* row = levels[j].ptr<int32_t>(y);
      for (int x = 0; x < width; ++x, ++i) {
        int64_t id;
        if (is_float) {
          const float v = as_float[i];
          if (!std::isfinite(v) || v != std::floor(v))
            throw Error(where, LevelName(j) + " " + Pixel(x, y) + " holds " + Number(v) +
                                   ", expected an integral mask id");
          if (v < -1.0f || static_cast<double>(v) >= static_cast<double>(num_rows))
            throw Error(where, LevelName(j) + " " + Pixel(x, y) + " holds id " + Number(v) +
                                   ", outside [-1, " + std::to_string(num_rows) +
                                   ") (the _f file has " + std::to_string(num_rows) + " rows)");
          id = static_cast<int64_t>(v);
        } else {
          id = as_int[i];
          if (id < -1 || id >= num_rows)
            throw Error(where, LevelName(j) + " " + Pixel(x, y) + " holds id " +
                                   std::to_string(id) + ", outside [-1, " +
                                   std::to_string(num_rows) + ") (the _f file has " +
                                   std::to_string(num_rows) + " rows)");
        }
        row[x] = static_cast<int32_t>(id);
      }
    }
  }
  return levels;
}

}  // namespace

LanguageMasks ReadLangSplatFeatures(const fs::path& language_features_dir,
                                    const std::string& stem) {
  const fs::path seg_path = SegPath(language_features_dir, stem);
  const fs::path feature_path = FeaturePath(language_features_dir, stem);
  std::error_code ec;
  const bool have_seg = fs::is_regular_file(seg_path, ec);
  const bool have_features = fs::is_regular_file(feature_path, ec);
  if (!have_seg && !have_features)
    throw Error(language_features_dir, "neither " + seg_path.filename().string() +
                                           " (mask ids) nor " + feature_path.filename().string() +
                                           " (mask features) exists");
  if (!have_seg)
    throw Error(seg_path, "LangSplat mask-id file (_s) not found, though " +
                              feature_path.filename().string() + " exists");
  if (!have_features)
    throw Error(feature_path, "LangSplat mask-feature file (_f) not found, though " +
                                  seg_path.filename().string() + " exists");

  const NpyArray features = ReadNpy(feature_path);
  const std::string fwhere = feature_path.string();
  if (features.dtype != NpyDType::kFloat32 && features.dtype != NpyDType::kFloat16)
    throw Error(fwhere, std::string("expected float32 or float16 features, found dtype ") +
                            NpyDTypeName(features.dtype));
  if (features.shape.size() != 2)
    throw Error(fwhere, "expected shape (M, D), found " + features.ShapeString());
  if (features.shape[1] <= 0)
    throw Error(fwhere, "feature dimension is 0 (shape " + features.ShapeString() + ")");
  if (features.shape[0] > std::numeric_limits<int>::max() ||
      features.shape[1] > std::numeric_limits<int>::max())
    throw Error(fwhere, "shape " + features.ShapeString() + " too large");
  const int64_t num_rows = features.shape[0];

  const NpyArray seg = ReadNpy(seg_path);
  const std::string swhere = seg_path.string();
  if (seg.dtype == NpyDType::kUInt8)
    throw Error(swhere, "mask ids must be float32, float16, int32 or int64 (uint8 cannot hold -1)");
  if (seg.shape.size() != 3)
    throw Error(swhere, "expected shape (4, H, W), found " + seg.ShapeString());
  if (seg.shape[0] != kMaskLevels)
    throw Error(swhere,
                "expected 4 mask levels (default, s, m, l), found " + std::to_string(seg.shape[0]));
  if (seg.shape[1] <= 0 || seg.shape[2] <= 0 || seg.shape[1] > std::numeric_limits<int>::max() ||
      seg.shape[2] > std::numeric_limits<int>::max())
    throw Error(swhere, "invalid image size in shape " + seg.ShapeString());

  LanguageMasks out;
  out.levels = ToIdMaps(seg, num_rows, swhere);
  ComputeLevelLayout(out.levels, num_rows, swhere + " with " + feature_path.filename().string(),
                     &out.level_begin, &out.level_count);

  const std::vector<float> values = features.ToFloat();
  out.features = Eigen::Map<const FeatureMatrix>(values.data(), num_rows, features.shape[1]);
  const int renormalised = CheckFeatureRows(&out.features, fwhere, /*renormalise=*/true);
  if (renormalised > 0)
    LOG(WARNING) << fwhere << ": " << renormalised << " of " << num_rows
                 << " feature rows were not unit length (beyond " << kNormTolerance
                 << ") and were renormalised";
  return out;
}

void WriteLangSplatFeatures(const fs::path& language_features_dir, const std::string& stem,
                            const LanguageMasks& masks) {
  const fs::path seg_path = SegPath(language_features_dir, stem);
  const fs::path feature_path = FeaturePath(language_features_dir, stem);
  const std::string where = seg_path.string();
  const cv::Size size = masks.levels[0].size();
  for (int j = 0; j < kMaskLevels; ++j) {
    const cv::Mat& level = masks.levels[j];
    if (level.empty() || level.type() != CV_32SC1)
      throw Error(where, LevelName(j) + " must be a non-empty CV_32S id map");
    if (level.size() != size)
      throw Error(where, LevelName(j) + " is " + std::to_string(level.cols) + "x" +
                             std::to_string(level.rows) + ", level 0 is " +
                             std::to_string(size.width) + "x" + std::to_string(size.height));
  }
  const int64_t num_rows = masks.features.rows();
  if (masks.features.cols() <= 0) throw Error(where, "feature dimension is 0");
  if (num_rows > kMaxFloatExactId)
    throw Error(where, "more than 2^24 masks cannot be stored exactly as float32 ids");
  std::array<int, kMaskLevels> begin{}, count{};
  ComputeLevelLayout(masks.levels, num_rows, where, &begin, &count);
  if (begin != masks.level_begin || count != masks.level_count)
    throw Error(where, "level_begin/level_count do not match the ids in the level maps");
  FeatureMatrix features = masks.features;
  CheckFeatureRows(&features, feature_path.string(), /*renormalise=*/false);

  // LangSplat stores the ids as float32; they are exact below 2^24 (checked above).
  std::vector<float> ids;
  ids.reserve(static_cast<size_t>(kMaskLevels) * size.area());
  for (int j = 0; j < kMaskLevels; ++j)
    for (int y = 0; y < size.height; ++y) {
      const int32_t* row = masks.levels[j].ptr<int32_t>(y);
      for (int x = 0; x < size.width; ++x) ids.push_back(static_cast<float>(row[x]));
    }
  const std::vector<float> rows(features.data(), features.data() + features.size());
  WriteNpy(feature_path, NpyArray::FromVector({num_rows, features.cols()}, rows));
  WriteNpy(seg_path, NpyArray::FromVector({kMaskLevels, size.height, size.width}, ids));
}

}  // namespace sg
