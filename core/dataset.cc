#include "core/dataset.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "core/config/config.h"
#include "core/error.h"
#include "core/io/blender.h"
#include "core/io/colmap.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/json_file.h"
#include "core/io/npy.h"
#include "core/scannet_dataset.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

std::string Stem(const std::string& name) { return fs::path(name).stem().string(); }

fs::path Under(const fs::path& root, const fs::path& p) { return p.is_absolute() ? p : root / p; }

void LoadColmap(const fs::path& root, const DatasetOptions& options, Dataset* d) {
  const fs::path sparse =
      fs::is_directory(root / "sparse" / "0") ? root / "sparse" / "0" : root / "sparse";
  const ColmapModel model = ReadColmapModel(sparse);
  const bool binary = fs::exists(sparse / "cameras.bin") && fs::exists(sparse / "images.bin") &&
                      fs::exists(sparse / "points3D.bin");
  const std::string cameras_file = (sparse / (binary ? "cameras.bin" : "cameras.txt")).string();
  const fs::path images = Under(root, options.images);
  if (!fs::is_directory(images)) throw Error(images, "image folder not found");
  for (const auto& [id, image] : model.images) {
    View view;
    view.name = Stem(image.name);
    view.image_path = images / image.name;
    view.camera = ToPinholeCamera(model.cameras.at(image.camera_id), cameras_file);
    view.pose = Pose::FromQuaternion(image.q, image.t);
    if (options.load_images) {
      RgbImage rgb = ReadRgbImage(view.image_path, options.background);
      if (rgb.rgb.cols != view.camera.width || rgb.rgb.rows != view.camera.height)
        throw Error(view.image_path, "image is " + std::to_string(rgb.rgb.cols) + "x" +
                                         std::to_string(rgb.rgb.rows) + " but its camera is " +
                                         std::to_string(view.camera.width) + "x" +
                                         std::to_string(view.camera.height));
      view.rgb = rgb.rgb;
      view.alpha = rgb.alpha;
    } else if (!fs::exists(view.image_path)) {
      throw Error(view.image_path, "image listed in the COLMAP model not found");
    }
    view.Downscale(options.image_downscale);
    d->views.push_back(std::move(view));
  }
  // COLMAP's order is by image id; sort by name so splits are stable, as 3DGS does.
  std::sort(d->views.begin(), d->views.end(),
            [](const View& a, const View& b) { return a.name < b.name; });
  for (const auto& [id, point] : model.points) {
    d->seed_points.push_back(point.xyz.cast<float>());
    d->seed_colors.emplace_back(point.rgb[0] / 255.0f, point.rgb[1] / 255.0f,
                                point.rgb[2] / 255.0f);
  }
}

void LoadBlender(const fs::path& root, const DatasetOptions& options, Dataset* d) {
  BlenderOptions bo;
  bo.background = options.background;
  bo.load_images = options.load_images;
  for (View& v : ReadBlenderTransforms(root / "transforms_train.json", bo)) {
    v.Downscale(options.image_downscale);
    d->train.push_back(static_cast<int>(d->views.size()));
    d->views.push_back(std::move(v));
  }
  if (fs::exists(root / "transforms_test.json")) {
    for (View& v : ReadBlenderTransforms(root / "transforms_test.json", bo)) {
      v.Downscale(options.image_downscale);
      v.name = "test/" + v.name;  // train and test both have r_0, r_1, ...
      d->test.push_back(static_cast<int>(d->views.size()));
      d->views.push_back(std::move(v));
    }
  }
}

void ReadSplit(const fs::path& path, Dataset* d) {
  const nlohmann::json j = ReadJsonFile(path);
  for (const char* key : {"train", "test"}) {
    if (!j.contains(key) || !j[key].is_array())
      throw Error(path, std::string("expected an array '") + key + "' of view names");
    for (const auto& name : j[key]) {
      if (!name.is_string()) throw Error(path, std::string("'") + key + "' must hold strings");
      const int v = d->FindView(name.get<std::string>());
      if (v < 0) throw Error(path, "view '" + name.get<std::string>() + "' is not in the scene");
      (std::string(key) == "train" ? d->train : d->test).push_back(v);
    }
  }
}

}  // namespace

DatasetOptions DatasetOptions::FromConfig(const Config& config) {
  DatasetOptions o;
  o.format = config.GetString("scene.format");
  o.images = config.GetString("scene.images");
  o.language_features = config.GetString("scene.language_features");
  o.text_features = config.GetString("scene.text_features");
  o.labels = config.GetString("scene.labels");
  o.semantic = config.GetString("scene.semantic");
  o.split_file = config.GetString("scene.split_file");
  const std::vector<double> bg = config.GetDoubleList("scene.background");
  o.background = Eigen::Vector3f(static_cast<float>(bg[0]), static_cast<float>(bg[1]),
                                 static_cast<float>(bg[2]));
  o.image_downscale = static_cast<int>(config.GetInt("scene.image_downscale"));
  o.test_every = static_cast<int>(config.GetInt("scene.test_every"));
  o.hold_out_labelled = config.GetBool("scene.hold_out_labelled");
  o.scannet_train_every = static_cast<int>(config.GetInt("scene.scannet_train_every"));
  o.scannet_test_every = static_cast<int>(config.GetInt("scene.scannet_test_every"));
  o.scannet_labels_tsv = config.GetString("scene.scannet_labels_tsv");
  return o;
}

void View::Downscale(int factor) {
  if (factor == 1) return;
  const int w = std::max(1, (camera.width + factor / 2) / factor);
  const int h = std::max(1, (camera.height + factor / 2) / factor);
  camera = camera.Resized(w, h);
  if (!rgb.empty()) cv::resize(rgb, rgb, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  if (!alpha.empty()) cv::resize(alpha, alpha, cv::Size(w, h), 0, 0, cv::INTER_AREA);
}

std::string View::FileStem() const {
  std::string stem = name;
  std::replace(stem.begin(), stem.end(), '/', '_');
  return stem;
}

int Dataset::FindView(const std::string& name) const {
  for (size_t i = 0; i < views.size(); ++i)
    if (views[i].name == name) return static_cast<int>(i);
  return -1;
}

namespace {

// A per-pixel map stored at the image's full size (masks, labels), brought to a downscaled
// view's size by nearest neighbour; any other size is left for the caller to reject.
cv::Mat AtViewSize(const cv::Mat& map, const View& view, int downscale) {
  const int W = view.camera.width, H = view.camera.height;
  if (downscale <= 1 || (map.cols == W && map.rows == H)) return map;
  const int w = std::max(1, (map.cols + downscale / 2) / downscale);
  const int h = std::max(1, (map.rows + downscale / 2) / downscale);
  if (w != W || h != H) return map;
  cv::Mat out;
  cv::resize(map, out, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  return out;
}

}  // namespace

LanguageMasks Dataset::LanguageFor(int view) const {
  if (!has_language()) throw Error(root, "scene has no language_features folder");
  const View& v = views.at(view);
  LanguageMasks masks = ReadLangSplatFeatures(language_dir, v.name);
  for (cv::Mat& level : masks.levels) level = AtViewSize(level, v, image_downscale);
  if (masks.width() != v.camera.width || masks.height() != v.camera.height)
    throw Error(language_dir / (v.name + "_s.npy"),
                "masks are " + std::to_string(masks.width()) + "x" +
                    std::to_string(masks.height()) + " but the image is " +
                    std::to_string(v.camera.width) + "x" + std::to_string(v.camera.height));
  return masks;
}

cv::Mat Dataset::SemanticFor(int view) const {
  if (scannet) return ScanNetSemanticFor(*this, view);
  if (!class_map) throw Error(root, "scene has no semantic/classes.json");
  const fs::path path = semantic_dir / (views.at(view).name + ".png");
  cv::Mat semantic = ReadSemanticLabels(path, *class_map);
  semantic = AtViewSize(semantic, views[view], image_downscale);
  const int W = views[view].camera.width, H = views[view].camera.height;
  if (semantic.cols != W || semantic.rows != H)
    throw Error(path, "label image size differs from the view's image");
  return semantic;
}

cv::Mat Dataset::DepthFor(int view) const {
  if (!scannet || scannet->depth_dir.empty()) throw Error(root, "scene has no depth/ folder");
  return ReadScanNetDepth(scannet->depth_dir / (views.at(view).name + ".png"));
}

Dataset LoadDataset(const fs::path& root, const DatasetOptions& options) {
  if (!fs::is_directory(root)) throw Error(root, "scene folder not found");
  if (options.image_downscale < 1) throw Error("scene.image_downscale", "must be at least 1");
  Dataset d;
  d.root = root;
  d.background = options.background;
  d.image_downscale = options.image_downscale;
  const bool blender = fs::exists(root / "transforms_train.json");
  const bool colmap = fs::is_directory(root / "sparse");
  if (options.format == "scannet" ||
      (options.format == "auto" && !blender && !colmap && IsScanNetExport(root))) {
    d.format = "scannet";
    LoadScanNetFrames(root, options, &d);
  } else if (options.format == "blender" || (options.format == "auto" && blender)) {
    d.format = "blender";
    LoadBlender(root, options, &d);
  } else if (options.format == "colmap" || (options.format == "auto" && colmap)) {
    d.format = "colmap";
    LoadColmap(root, options, &d);
  } else if (options.format != "auto") {
    throw Error("scene.format",
                "unknown format '" + options.format + "' (valid: auto, colmap, blender, scannet)");
  } else {
    throw Error(root,
                "neither a COLMAP scene (sparse/, images/), a Blender scene "
                "(transforms_train.json) nor ScanNet's exported frames (color/, pose/, "
                "intrinsic/)");
  }
  if (d.views.empty()) throw Error(root, "scene has no views");

  fs::path labels_dir = options.labels.empty() ? root / "label" : Under(root, options.labels);
  if (options.labels.empty() && !fs::is_directory(labels_dir)) {
    // The LERF-OVS release keeps labels beside the scenes: <release>/label/<scene>/.
    fs::path scene = root.lexically_normal();
    if (scene.filename().empty()) scene = scene.parent_path();
    const fs::path release_labels = scene.parent_path() / "label" / scene.filename();
    if (fs::is_directory(release_labels)) labels_dir = release_labels;
  }
  if (!options.labels.empty() && !fs::is_directory(labels_dir))
    throw Error(labels_dir, "label folder not found");
  if (fs::is_directory(labels_dir)) {
    for (const auto& entry : fs::directory_iterator(labels_dir)) {
      if (entry.path().extension() != ".json") continue;
      const std::string name = entry.path().stem().string();
      if (d.FindView(name) < 0)
        throw Error(entry.path(), "label for a view that is not in the scene");
      d.labels[name] = ReadLerfLabel(entry.path());
    }
  }

  if (d.format == "colmap") {
    const fs::path split =
        options.split_file.empty() ? root / "split.json" : Under(root, options.split_file);
    if (!options.split_file.empty() && !fs::exists(split))
      throw Error(split, "split file not found");
    if (fs::exists(split)) {
      ReadSplit(split, &d);
      d.split = "the split file " + split.filename().string();
    } else if (!d.labels.empty()) {
      for (size_t v = 0; v < d.views.size(); ++v) {
        const bool labelled = d.labels.count(d.views[v].name) > 0;
        if (labelled) d.test.push_back(static_cast<int>(v));
        if (!labelled || !options.hold_out_labelled) d.train.push_back(static_cast<int>(v));
      }
      d.split = options.hold_out_labelled
                    ? "labelled frames held out of training (scene.hold_out_labelled)"
                    : "every image trains, the labelled frames are evaluated (LangSplat)";
    } else {
      for (size_t v = 0; v < d.views.size(); ++v) {
        const bool held_out = options.test_every > 0 && v % options.test_every == 0;
        (held_out ? d.test : d.train).push_back(static_cast<int>(v));
      }
      d.split = options.test_every > 0
                    ? "every " + std::to_string(options.test_every) + "-th image held out"
                    : "every image trains, none held out";
    }
  } else if (d.format == "blender") {
    d.split = "the scene's transforms_train.json and transforms_test.json";
  }
  if (d.train.empty()) throw Error(root, "no training views");

  if (fs::is_directory(Under(root, options.language_features))) {
    d.language_dir = Under(root, options.language_features);
    for (int v : d.train) {
      const fs::path s = d.language_dir / (d.views[v].name + "_s.npy");
      if (!fs::exists(s))
        throw Error(s, "masks missing for training view '" + d.views[v].name + "'");
    }
  }
  if (fs::exists(Under(root, options.text_features))) {
    d.text_features = ReadTextFeaturesJson(Under(root, options.text_features));
    // Queries compare text embeddings with the masks' CLIP features: their sizes must agree.
    const fs::path first = d.language_dir / (d.views[d.train[0]].name + "_f.npy");
    if (d.has_language() && fs::exists(first)) {
      const NpyArray f = ReadNpy(first);
      if (f.shape.size() == 2 && f.shape[1] != d.text_features->embeddings.cols())
        throw Error(Under(root, options.text_features),
                    "text embeddings have " + std::to_string(d.text_features->embeddings.cols()) +
                        " dimensions, the masks' CLIP features (" + first.filename().string() +
                        ") " + std::to_string(f.shape[1]));
    }
  }
  const fs::path semantic = Under(root, options.semantic);
  if (!d.scannet && fs::exists(semantic / "classes.json")) {
    d.class_map = ReadClassMap(semantic / "classes.json");
    d.semantic_dir = semantic;
  }
  return d;
}

std::string DescribeDataset(const Dataset& d) {
  std::ostringstream s;
  const Camera& c = d.views.front().camera;
  s << "scene " << d.root.string() << " (" << d.format << ")\n";
  s << "  views: " << d.views.size() << " (" << d.train.size() << " train, " << d.test.size()
    << " test), " << c.width << "x" << c.height << ", fx " << c.fx << "\n";
  s << "  split: " << d.split << "\n";
  s << "  seed points: " << d.seed_points.size() << "\n";
  if (d.has_language()) {
    // Every view's masks are read (and so checked); the counts are over training views.
    std::array<double, kMaskLevels> per_level{};
    int dim = 0;
    const std::set<int> train(d.train.begin(), d.train.end());
    for (size_t v = 0; v < d.views.size(); ++v) {
      if (!train.count(static_cast<int>(v)) &&
          !fs::exists(d.language_dir / (d.views[v].name + "_s.npy")))
        continue;
      const LanguageMasks m = d.LanguageFor(static_cast<int>(v));
      if (!train.count(static_cast<int>(v))) continue;
      for (int l = 0; l < kMaskLevels; ++l) per_level[l] += m.level_count[l];
      dim = static_cast<int>(m.features.cols());
    }
    s << "  SAM masks per training view (default/s/m/l):";
    for (int l = 0; l < kMaskLevels; ++l) s << (l ? " / " : " ") << per_level[l] / d.train.size();
    s << ", feature dim " << dim << "\n";
  } else {
    s << "  SAM masks: none (segmentation losses will be skipped)\n";
  }
  if (!d.labels.empty()) {
    std::set<std::string> categories;
    for (const auto& [name, label] : d.labels)
      for (const std::string& cat : label.Categories()) categories.insert(cat);
    s << "  LERF labels: " << d.labels.size() << " frames, " << categories.size() << " categories:";
    for (const std::string& cat : categories) s << " '" << cat << "'";
    s << "\n";
  }
  if (d.text_features)
    s << "  text features: " << d.text_features->names.size() << " names, dim "
      << d.text_features->embeddings.cols() << "\n";
  if (d.class_map) s << "  semantic classes: " << d.class_map->classes.size() << "\n";
  if (d.scannet) s << DescribeScanNetParts(*d.scannet);
  return s.str();
}

double CameraExtent(const Dataset& d) {
  if (d.train.empty()) throw Error(d.root, "no training views");
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int v : d.train) mean += d.views[v].pose.Center();
  mean /= static_cast<double>(d.train.size());
  double radius = 0;
  for (int v : d.train) radius = std::max(radius, (d.views[v].pose.Center() - mean).norm());
  return 1.1 * std::max(radius, 1e-6);
}

}  // namespace sg
