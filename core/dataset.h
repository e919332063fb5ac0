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

class Config;

// Where the parts of a scene are and how to read them; the config's `scene.*` keys (documented in
// core/config/default_schema.cc) fill it, and relative paths are relative to the scene folder.
struct DatasetOptions {
  std::string format = "auto";  // auto, colmap or blender
  std::filesystem::path images = "images";
  std::filesystem::path language_features = "language_features";
  std::filesystem::path text_features = "text_features.json";
  // LERF-OVS keeps labels outside the scene folder (label/<scene>/); empty: <root>/label.
  std::filesystem::path labels;
  std::filesystem::path semantic = "semantic";
  std::filesystem::path split_file;     // empty: <root>/split.json when present
  Eigen::Vector3f background{1, 1, 1};  // for RGBA images
  int image_downscale = 1;
  int test_every = 0;  // without a split file or labels, hold out every n-th view (0: none)
  // With LERF labels and no split file: false trains on every image and evaluates the labelled
  // frames (LangSplat, OpenGaussian); true holds the labelled frames out (novel views).
  bool hold_out_labelled = false;
  bool load_images = true;

  static DatasetOptions FromConfig(const Config& config);
};

struct Dataset {
  std::filesystem::path root;
  std::string format;  // "colmap" or "blender"
  int image_downscale = 1;
  std::vector<View> views;
  std::vector<int> train, test;  // indices into views
  std::string split;  // how train and test were chosen, in words (for metrics and tables)
  std::vector<Eigen::Vector3f> seed_points, seed_colors;  // COLMAP points3D (colours in [0, 1])
  Eigen::Vector3f background{1, 1, 1};                    // scene.background: renders and RGBA

  std::filesystem::path language_dir;            // empty when the scene has no SAM masks
  std::map<std::string, LerfFrameLabel> labels;  // by view name
  std::optional<TextFeatures> text_features;
  std::optional<ClassMap> class_map;
  std::filesystem::path semantic_dir;  // per-view label PNGs, when class_map is set

  bool has_language() const { return !language_dir.empty(); }
  int FindView(const std::string& name) const;  // -1 when absent
  // The views results are measured on: the test views, or the training views when there are none.
  const std::vector<int>& EvaluationViews() const { return test.empty() ? train : test; }
  // Masks and features of one view, read on demand (they are large for real scenes) and checked
  // against the view's image size; masks at the full size of a downscaled image are downscaled.
  LanguageMasks LanguageFor(int view) const;
  cv::Mat SemanticFor(int view) const;  // CV_32S labels of the class map
};

// Reads `root`: a COLMAP scene (sparse/0 or sparse, images/) or a Blender scene
// (transforms_train.json, transforms_test.json). Errors name the file and the problem.
Dataset LoadDataset(const std::filesystem::path& root, const DatasetOptions& options = {});

// 3DGS getNerfppNorm's radius: 1.1 x the largest distance of a training camera from their mean
// centre (the "scene extent" that scales learning rates and densification).
double CameraExtent(const Dataset& dataset);

// A few lines describing what was loaded (views, sizes, masks per level, labels, classes).
std::string DescribeDataset(const Dataset& dataset);

}  // namespace sg
