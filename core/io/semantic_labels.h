// Per-pixel semantic label PNGs (ScanNet protocol) with a class map JSON:
//   {"classes": ["wall", "floor", ...], "ignore_label": 255}
// Pixel value c < classes.size() is class c; ignore_label marks unlabelled pixels.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace sg {

struct ClassMap {
  std::vector<std::string> classes;
  int ignore_label = 255;
  int Find(const std::string& name) const;  // -1 when absent
};

ClassMap ReadClassMap(const std::filesystem::path& path);
void WriteClassMap(const std::filesystem::path& path, const ClassMap& map);

// CV_32S labels; values other than class ids and ignore_label are an error naming the file.
cv::Mat ReadSemanticLabels(const std::filesystem::path& path, const ClassMap& map);
void WriteSemanticLabels(const std::filesystem::path& path, const cv::Mat& labels,
                         const ClassMap& map);

}  // namespace sg
