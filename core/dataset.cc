#include "core/dataset.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/io/blender.h"
#include "core/io/colmap.h"
#include "core/io/file.h"
#include "core/io/image.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

std::string Stem(const std::string& name) { return fs::path(name).stem().string(); }

void LoadColmap(const fs::path& root, const DatasetOptions& options, Dataset* d) {
  const fs::path sparse = fs::is_directory(root / "sparse" / "0") ? root / "sparse" / "0" : root / "sparse";
  const ColmapModel model = ReadColmapModel(sparse);
  const bool binary = fs::exists(sparse / "cameras.bin") && fs::exists(sparse / "images.bin") &&
                      fs::exists(sparse / "points3D.bin");
  const std::string cameras_file = (sparse / (binary ? "cameras.bin" : "cameras.txt")).string();
  const fs::path images = root / "images";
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
    d->views.push_back(std::move(view));
  }
  // COLMAP's order is by image id; sort by name so splits are stable, as 3DGS does.
  std::sort(d->views.begin(), d->views.end(),
            [](const View& a, const View& b) { return a.name < b.name; });
  for (const auto& [id, point] : model.points) {
    d->seed_points.push_back(point.xyz.cast<float>());
    d->seed_colors.emplace_back(point.rgb[0] / 255.0f, point.rgb[1] / 255.0f, point.rgb[2] / 255.0f);
  }
}

void LoadBlender(const fs::path& root, const DatasetOptions& options, Dataset* d) {
  BlenderOptions bo;
  bo.background = options.background;
  bo.load_images = options.load_images;
  for (View& v : ReadBlenderTransforms(root / "transforms_train.json", bo)) {
    d->train.push_back(static_cast<int>(d->views.size()));
    d->views.push_back(std::move(v));
  }
  if (fs::exists(root / "transforms_test.json")) {
    for (View& v : ReadBlenderTransforms(root / "transforms_test.json", bo)) {
      v.name = "test/" + v.name;  // train and test both have r_0, r_1, ...
      d->test.push_back(static_cast<int>(d->views.size()));
      d->views.push_back(std::move(v));
    }
  }
}

void ReadSplit(const fs::path& path, Dataset* d) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadFileBytes(path));
  } catch (const nlohmann::json::exception& e) {
    throw Error(path, std::string("bad JSON: ") + e.what());
  }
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

int Dataset::FindView(const std::string& name) const {
  for (size_t i = 0; i < views.size(); ++i)
    if (views[i].name == name) return static_cast<int>(i);
  return -1;
}

LanguageMasks Dataset::LanguageFor(int view) const {
  if (!has_language()) throw Error(root, "scene has no language_features folder");
  const View& v = views.at(view);
  LanguageMasks masks = ReadLangSplatFeatures(language_dir, v.name);
  if (masks.width() != v.camera.width || masks.height() != v.camera.height)
    throw Error(language_dir / (v.name + "_s.npy"),
                "masks are " + std::to_string(masks.width()) + "x" + std::to_string(masks.height()) +
                    " but the image is " + std::to_string(v.camera.width) + "x" +
                    std::to_string(v.camera.height));
  return masks;
}

cv::Mat Dataset::SemanticFor(int view) const {
  if (!class_map) throw Error(root, "scene has no semantic/classes.json");
  const fs::path path = semantic_dir / (views.at(view).name + ".png");
  cv::Mat semantic = ReadSemanticLabels(path, *class_map);
  if (semantic.cols != views[view].camera.width || semantic.rows != views[view].camera.height)
    throw Error(path, "label image size differs from the view's image");
  return semantic;
}

Dataset LoadDataset(const fs::path& root, const DatasetOptions& options) {
  if (!fs::is_directory(root)) throw Error(root, "scene folder not found");
  Dataset d;
  d.root = root;
  if (fs::exists(root / "transforms_train.json")) {
    d.format = "blender";
    LoadBlender(root, options, &d);
  } else if (fs::is_directory(root / "sparse")) {
    d.format = "colmap";
    LoadColmap(root, options, &d);
  } else {
    throw Error(root, "neither a COLMAP scene (sparse/, images/) nor a Blender scene "
                      "(transforms_train.json)");
  }
  if (d.views.empty()) throw Error(root, "scene has no views");

  const fs::path labels_dir = options.labels_dir.empty() ? root / "label" : options.labels_dir;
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
    if (fs::exists(root / "split.json")) {
      ReadSplit(root / "split.json", &d);
    } else {
      for (size_t v = 0; v < d.views.size(); ++v) {
        const bool held_out = d.labels.empty() ? options.test_every > 0 && v % options.test_every == 0
                                               : d.labels.count(d.views[v].name) > 0;
        (held_out ? d.test : d.train).push_back(static_cast<int>(v));
      }
    }
  }
  if (d.train.empty()) throw Error(root, "no training views");

  if (fs::is_directory(root / "language_features")) {
    d.language_dir = root / "language_features";
    for (int v : d.train) {
      const fs::path s = d.language_dir / (d.views[v].name + "_s.npy");
      if (!fs::exists(s)) throw Error(s, "masks missing for training view '" + d.views[v].name + "'");
    }
  }
  if (fs::exists(root / "text_features.json"))
    d.text_features = ReadTextFeaturesJson(root / "text_features.json");
  if (fs::exists(root / "semantic" / "classes.json")) {
    d.class_map = ReadClassMap(root / "semantic" / "classes.json");
    d.semantic_dir = root / "semantic";
  }
  return d;
}

std::string DescribeDataset(const Dataset& d) {
  std::ostringstream s;
  const Camera& c = d.views.front().camera;
  s << "scene " << d.root.string() << " (" << d.format << ")\n";
  s << "  views: " << d.views.size() << " (" << d.train.size() << " train, " << d.test.size()
    << " test), " << c.width << "x" << c.height << ", fx " << c.fx << "\n";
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
  return s.str();
}

}  // namespace sg
