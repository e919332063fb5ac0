// LangSplat's preprocessing output, `language_features/<stem>_s.npy` and `<stem>_f.npy`:
// _s is float32 (4, H, W) with levels 0=default, 1=s, 2=m, 3=l; each pixel holds a global row index
// into _f (the ids of level j follow those of level j-1), -1 where no mask covers the pixel.
// _f is float32 (M_total, 512), one L2-normalised CLIP embedding per mask, rows [default|s|m|l].
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

namespace sg {

constexpr int kMaskLevels = 4;
constexpr int kClipDim = 512;
enum MaskLevel { kLevelDefault = 0, kLevelSmall = 1, kLevelMiddle = 2, kLevelLarge = 3 };

using FeatureMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct LanguageMasks {
  std::array<cv::Mat, kMaskLevels> levels;  // CV_32S, H x W, row index into features or -1
  FeatureMatrix features;                   // M_total x D
  // Rows of `features` belonging to each level: [level_begin[j], level_begin[j] + level_count[j]).
  std::array<int, kMaskLevels> level_begin{0, 0, 0, 0};
  std::array<int, kMaskLevels> level_count{0, 0, 0, 0};

  int height() const { return levels[0].rows; }
  int width() const { return levels[0].cols; }
};

// Checks: 4 levels of the same size, every id integral and in [-1, M_total), ids of each level
// after those of the previous one, feature rows finite with unit norm (within 1e-2; renormalised).
// A level with no masks (all -1) is accepted and has level_count 0.
LanguageMasks ReadLangSplatFeatures(const std::filesystem::path& language_features_dir,
                                    const std::string& stem);
void WriteLangSplatFeatures(const std::filesystem::path& language_features_dir,
                            const std::string& stem, const LanguageMasks& masks);

}  // namespace sg
