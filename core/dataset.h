// A scene as the pipeline sees it, read through the format readers: posed views (COLMAP,
// NeRF/Blender or ScanNet's exported frames), seed points, and whichever of SAM masks with CLIP
// features (LangSplat layout), LERF-OVS labels, text features and semantic labels the folder has.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/io/langsplat.h"
#include "core/io/lerf_labels.h"
#include "core/io/scannet.h"
#include "core/io/semantic_labels.h"
#include "core/io/text_features.h"
#include "core/view.h"

namespace sg {

class Config;

// Where the parts of a scene are and how to read them; the config's `scene.*` keys (documented in
// core/config/default_schema.cc) fill it, and relative paths are relative to the scene folder.
struct DatasetOptions {
  std::string format = "auto";  // auto, colmap, blender or scannet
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
  // ScanNet: frames whose index is a multiple of train_every train (SuperGSeg: 20), the frames in
  // between are test, of which every test_every-th is kept; the tsv mapping label-filt's raw ids
  // (empty: <root>/scannetv2-labels.combined.tsv, else the one beside the scene folder).
  int scannet_train_every = 20;
  int scannet_test_every = 1;
  std::filesystem::path scannet_labels_tsv;
  bool load_images = true;

  static DatasetOptions FromConfig(const Config& config);
};

// What a ScanNet scene has besides its frames.
struct ScanNetParts {
  std::filesystem::path label_dir;          // label-filt/, empty when absent
  std::filesystem::path depth_dir;          // depth/, empty when absent
  std::filesystem::path mesh, mesh_labels;  // <scene>_vh_clean_2{,.labels}.ply, empty when absent
  std::map<int, int> nyu40_of_raw;          // the tsv, when label_dir is set
  // Raw ids met in label-filt/ that the tsv lacks (their pixels are ignored; said once).
  std::shared_ptr<UnmappedLabels> unmapped = std::make_shared<UnmappedLabels>();
};

struct Dataset {
  std::filesystem::path root;
  std::string format;  // "colmap", "blender" or "scannet"
  int image_downscale = 1;
  std::vector<View> views;
  std::vector<int> train, test;  // indices into views
  std::string split;  // how train and test were chosen, in words (for metrics and tables)
  // COLMAP points3D or ScanNet mesh vertices (colours in [0, 1])
  std::vector<Eigen::Vector3f> seed_points, seed_colors;
  Eigen::Vector3f background{1, 1, 1};  // scene.background: renders and RGBA

  std::filesystem::path language_dir;            // empty when the scene has no SAM masks
  std::map<std::string, LerfFrameLabel> labels;  // by view name
  std::optional<TextFeatures> text_features;
  std::optional<ClassMap> class_map;
  std::filesystem::path semantic_dir;   // per-view label PNGs, when class_map is set
  std::optional<ScanNetParts> scannet;  // format "scannet": class_map is the 20 classes

  bool has_language() const { return !language_dir.empty(); }
  int FindView(const std::string& name) const;  // -1 when absent
  // The views results are measured on: the test views, or the training views when there are none.
  const std::vector<int>& EvaluationViews() const { return test.empty() ? train : test; }
  // Masks and features of one view, read on demand (they are large for real scenes) and checked
  // against the view's image size; masks at the full size of a downscaled image are downscaled.
  LanguageMasks LanguageFor(int view) const;
  // CV_32S labels of the class map; a ScanNet view's label-filt image mapped to the 20 classes,
  // at the view's size (nearest neighbour).
  cv::Mat SemanticFor(int view) const;
  cv::Mat DepthFor(int view) const;  // ScanNet: CV_32F metres at the depth camera's size
};

// Reads `root`: a COLMAP scene (sparse/0 or sparse, images/), a Blender scene
// (transforms_train.json, transforms_test.json) or ScanNet's exported frames (color/, pose/,
// intrinsic/; core/io/scannet.h). Errors name the file and the problem.
Dataset LoadDataset(const std::filesystem::path& root, const DatasetOptions& options = {});

// 3DGS getNerfppNorm's radius: 1.1 x the largest distance of a training camera from their mean
// centre (the "scene extent" that scales learning rates and densification).
double CameraExtent(const Dataset& dataset);

// A few lines describing what was loaded (views, sizes, masks per level, labels, classes).
std::string DescribeDataset(const Dataset& dataset);

}  // namespace sg
