// A scene as the pipeline sees it, read through the format readers: posed views (COLMAP or
// NeRF/Blender), seed points, and whichever of SAM masks with CLIP features (LangSplat layout),
// LERF-OVS labels, text features and semantic labels the folder has.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/io/langsplat.h"
#include "core/io/lerf_labels.h"
#include "core/io/semantic_labels.h"
#include "core/io/text_features.h"
#include "core/view.h"

namespace sg {

struct DatasetOptions {
  Eigen::Vector3f background{1, 1, 1};  // for RGBA images
  bool load_images = true;
  // LERF-OVS keeps labels outside the scene folder (label/<scene>/); empty: <root>/label.
  std::filesystem::path labels_dir;
  int test_every = 8;  // without split.json or labels, every n-th view is held out (LLFF style)
};

struct Dataset {
  std::filesystem::path root;
  std::string format;  // "colmap" or "blender"
  std::vector<View> views;
  std::vector<int> train, test;  // indices into views
  std::vector<Eigen::Vector3f> seed_points, seed_colors;  // COLMAP points3D (colours in [0, 1])

  std::filesystem::path language_dir;           // empty when the scene has no SAM masks
  std::map<std::string, LerfFrameLabel> labels;  // by view name
  std::optional<TextFeatures> text_features;
  std::optional<ClassMap> class_map;
  std::filesystem::path semantic_dir;  // per-view label PNGs, when class_map is set

  bool has_language() const { return !language_dir.empty(); }
  int FindView(const std::string& name) const;  // -1 when absent
  // Masks and features of one view, read on demand (they are large for real scenes) and checked
  // against the view's image size.
  LanguageMasks LanguageFor(int view) const;
  cv::Mat SemanticFor(int view) const;  // CV_32S labels of the class map
};

// Reads `root`: a COLMAP scene (sparse/0 or sparse, images/) or a Blender scene
// (transforms_train.json, transforms_test.json). Errors name the file and the problem.
Dataset LoadDataset(const std::filesystem::path& root, const DatasetOptions& options = {});

// A few lines describing what was loaded (views, sizes, masks per level, labels, classes).
std::string DescribeDataset(const Dataset& dataset);

}  // namespace sg
