#include "core/synthetic/scene_writer.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/io/colmap.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/lerf_labels.h"
#include "core/io/npy.h"
#include "core/io/semantic_labels.h"
#include "core/synthetic/clip_vocabulary.h"
#include "core/synthetic/ray_caster.h"
#include "core/synthetic/scannet_writer.h"
#include "core/synthetic/scene_files.h"

namespace fs = std::filesystem;

namespace sg::synthetic {
namespace {

// LERF-style polygons of each visible object (stuff excluded): one polygon per outer contour.
LerfFrameLabel MakeLerfLabel(const SceneLayout& layout, const CameraView& view,
                             const RenderedView& render, const std::string& image_extension) {
  LerfFrameLabel label;
  label.image_name = view.name + image_extension;
  label.width = view.camera.width;
  label.height = view.camera.height;
  for (size_t o = 0; o < layout.objects.size(); ++o) {
    if (layout.objects[o].stuff) continue;
    cv::Mat mask = render.object_ids == static_cast<int>(o);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    for (const auto& contour : contours) {
      if (contour.size() < 3) continue;
      LerfObject object;
      object.category = layout.objects[o].category;
      object.group = static_cast<int>(o) + 1;
      for (const cv::Point& p : contour) object.polygon.emplace_back(p.x, p.y);
      label.objects.push_back(std::move(object));
    }
  }
  return label;
}

// Seed points: surface points seen in training views, with COLMAP-style tracks.
void AddSeedPoints(const std::vector<CameraView>& views, const std::vector<RenderedView>& renders,
                   int count, uint64_t seed, ColmapModel* model) {
  std::mt19937_64 rng(seed ^ 0xbb67ae8584caa73bULL);
  std::normal_distribution<double> noise(0, 0.003);
  std::vector<int> train;
  for (size_t v = 0; v < views.size(); ++v)
    if (!views[v].test) train.push_back(static_cast<int>(v));
  int64_t next_id = 1;
  for (int attempt = 0; attempt < 20 * count && static_cast<int>(model->points.size()) < count;
       ++attempt) {
    const int v = train[std::uniform_int_distribution<size_t>(0, train.size() - 1)(rng)];
    const RenderedView& r = renders[v];
    const int x = std::uniform_int_distribution<int>(0, r.depth.cols - 1)(rng);
    const int y = std::uniform_int_distribution<int>(0, r.depth.rows - 1)(rng);
    if (r.depth.at<float>(y, x) <= 0) continue;
    const cv::Vec3f p = r.points.at<cv::Vec3f>(y, x);
    ColmapPoint3D point;
    point.id = next_id;
    point.xyz =
        Eigen::Vector3d(p[0], p[1], p[2]) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const cv::Vec3f c = r.rgb.at<cv::Vec3f>(y, x);
    for (int k = 0; k < 3; ++k)
      point.rgb[k] = static_cast<uint8_t>(std::clamp(c[k], 0.0f, 1.0f) * 255.0f + 0.5f);
    for (int u : train) {
      const Eigen::Vector3d xc = views[u].pose.ToCamera(point.xyz);
      if (xc.z() <= 0.2) continue;
      const Eigen::Vector2d px = ProjectToPixel(views[u].camera, xc);
      const int ix = static_cast<int>(px.x()), iy = static_cast<int>(px.y());
      if (px.x() < 0 || px.y() < 0 || ix >= r.depth.cols || iy >= r.depth.rows) continue;
      const float d = renders[u].depth.at<float>(iy, ix);
      if (d <= 0 || std::abs(d - xc.z()) > 0.02 * xc.z()) continue;  // occluded
      ColmapImage& image = model->images.at(u + 1);
      point.track.emplace_back(u + 1, static_cast<int>(image.points2d.size()));
      image.points2d.push_back(px);
      image.point3d_ids.push_back(point.id);
    }
    if (point.track.size() < 2) {  // COLMAP keeps points triangulated from two views or more
      for (const auto& [image_id, index] : point.track) {
        model->images.at(image_id).points2d.pop_back();
        model->images.at(image_id).point3d_ids.pop_back();
        (void)index;
      }
      continue;
    }
    model->points[next_id++] = point;
  }
}

}  // namespace

SynthSummary GenerateSyntheticScene(const fs::path& out_dir, const SynthOptions& options) {
  return GenerateSyntheticScene(out_dir, Presets().Require(options.preset, "--preset"), options);
}

SynthSummary GenerateSyntheticScene(const fs::path& out_dir, const Preset& preset,
                                    const SynthOptions& options) {
  if (preset.ground_truth_every < 1) throw Error("scene preset", "ground_truth_every must be >= 1");
  if (options.layout != "scene" && options.layout != "scannet")
    throw Error("--layout", "unknown layout '" + options.layout + "' (valid: scene, scannet)");
  const SceneLayout layout = MakeSceneLayout(preset, options.seed);
  if (options.layout == "scannet") {
    StagedDirectory staged(out_dir, options.overwrite);
    fs::path name = out_dir.lexically_normal();
    if (name.filename().empty()) name = name.parent_path();
    SynthSummary summary =
        WriteScanNetScene(staged.path(), name.filename().string(), layout, preset, options);
    summary.scene = out_dir;
    staged.Commit();
    return summary;
  }
  const TextFeatures& vocabulary = ClipVocabulary();
  const Eigen::VectorXf gap = ModalityGapDirection(vocabulary, options.seed);
  const ClassMap classes = MakeClassMap(layout);

  StagedDirectory staged(out_dir, options.overwrite);
  const bool release = !preset.release_scene.empty();
  const fs::path dir = release ? staged.path() / preset.release_scene : staged.path();
  const fs::path label_dir =
      release ? staged.path() / "label" / preset.release_scene : dir / "label";
  const std::string& ext = preset.image_extension;
  SynthSummary summary;
  summary.scene = release ? out_dir / preset.release_scene : out_dir;
  if (release) summary.labels = fs::path("..") / "label" / preset.release_scene;
  summary.width = preset.width;
  summary.height = preset.height;
  for (const SceneObject& o : layout.objects) (o.stuff ? summary.stuff : summary.objects)++;
  summary.parts = static_cast<int>(layout.parts.size());

  ColmapModel model;
  ColmapCamera camera;
  camera.id = 1;
  camera.model = "PINHOLE";
  camera.width = preset.width;
  camera.height = preset.height;
  const Camera& c = layout.views.front().camera;
  camera.params = {c.fx, c.fy, c.cx, c.cy};
  model.cameras[1] = camera;

  std::vector<RenderedView> renders(layout.views.size());
  int train_index = 0;
  nlohmann::json split{{"train", nlohmann::json::array()}, {"test", nlohmann::json::array()}};
  for (size_t v = 0; v < layout.views.size(); ++v) {
    const CameraView& view = layout.views[v];
    RenderedView& r = renders[v];
    r = RenderView(layout, view, preset.supersampling);
    const int H = preset.height, W = preset.width;

    WriteImage(dir / "images" / (view.name + ext), r.rgb);
    const LanguageMasks masks =
        SimulateSam(layout, r, vocabulary, gap, options.faults, options.seed * 7919 + v);
    WriteLangSplatFeatures(dir / "language_features", view.name, masks);
    summary.masks += static_cast<int>(masks.features.rows());

    cv::Mat semantic(H, W, CV_32S, cv::Scalar(classes.ignore_label));
    for (int k = 0; k < H * W; ++k) {
      const int o = r.object_ids.ptr<int>()[k];
      if (o >= 0) semantic.ptr<int>()[k] = classes.Find(layout.objects[o].category);
    }
    WriteSemanticLabels(dir / "semantic" / (view.name + ".png"), semantic, classes);

    if (view.test || train_index++ % preset.ground_truth_every == 0)
      WriteGroundTruth(dir / "gt", view.name, layout, r);

    if (view.test) {
      WriteLerfLabel(label_dir / (view.name + ".json"), MakeLerfLabel(layout, view, r, ext));
      if (release) WriteImage(label_dir / (view.name + ext), r.rgb);  // the release has a copy
    }
    // Seed points need only the colour, depth and surface points of each view.
    r.amodal.clear();
    r.object_ids.release();
    r.part_ids.release();
    split[view.test ? "test" : "train"].push_back(view.name);
    (view.test ? summary.test_views : summary.train_views)++;

    ColmapImage image;
    image.id = static_cast<int>(v) + 1;
    image.q = view.pose.Rotation();
    image.t = view.pose.t;
    image.camera_id = 1;
    image.name = view.name + ext;
    model.images[image.id] = image;
    if (options.progress)
      options.progress(static_cast<int>(v) + 1, static_cast<int>(layout.views.size()));
  }
  AddSeedPoints(layout.views, renders, preset.seed_points, options.seed, &model);
  summary.points = static_cast<int>(model.points.size());
  WriteColmapText(model, dir / "sparse" / "0");

  WriteTextFeaturesJson(dir / "text_features.json", vocabulary);
  WriteClassMap(dir / "semantic" / "classes.json", classes);
  // The release has no split file: its labelled frames are the evaluated ones.
  if (!release) WriteFileAtomic(dir / "split.json", split.dump(2) + "\n");
  WriteFileAtomic(
      dir / "scene.json",
      SceneJson(layout, options, preset, release ? "LERF-OVS release" : "scene folder").dump(2) +
          "\n");
  staged.Commit();
  return summary;
}

}  // namespace sg::synthetic
