#include "experiments/pipeline/stage1_evaluation.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "core/eval/feature_grouping.h"
#include "core/io/image.h"
#include "core/io/json_file.h"
#include "core/model/stage1_renderer.h"
#include "core/model/superg_set.h"
#include "core/raster_camera.h"
#include "core/visualize.h"
#include "experiments/pipeline/fit_gaussians.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

// Labels at the render's size (ground truth is stored at the full image size).
cv::Mat ReadIds(const fs::path& file, int width, int height) {
  cv::Mat ids = ReadLabelImage(file) - 1;
  if (ids.cols != width || ids.rows != height)
    cv::resize(ids, ids, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  return ids;
}

// The instance and part ARIs of one rendered test view against the gt/ id images.
void ScoreGrouping(const View& view, const Stage1Image& image, const fs::path& instance_file,
                   const fs::path& part_file, const Stage1EvaluationOptions& o,
                   Stage1ViewMetrics* m) {
  const int W = view.camera.width, H = view.camera.height, plane = W * H;
  const cv::Mat objects = ReadIds(instance_file, W, H), parts = ReadIds(part_file, W, H);
  std::vector<int> pixels, truth;
  std::map<int, std::vector<int>> of_object;
  for (int p = 0; p < plane; ++p) {
    const int object = objects.ptr<int>()[p];
    if (object < 0) continue;
    pixels.push_back(p);
    truth.push_back(object);
    of_object[object].push_back(p);
  }
  if (!pixels.empty())
    m->instance_ari = AdjustedRandIndex(
        truth, GroupByCosine(image.instance.data(), image.instance_dim, plane, pixels, o.tau_ins));
  double sum = 0;
  int counted = 0;
  for (const auto& [object, members] : of_object) {
    std::vector<int> labels;
    std::set<int> distinct;
    for (int p : members) {
      labels.push_back(parts.ptr<int>()[p] + 1);  // 0: the object's body outside its parts
      distinct.insert(labels.back());
    }
    if (distinct.size() < 2 || static_cast<int>(members.size()) < o.min_object_pixels) continue;
    const double ari =
        AdjustedRandIndex(labels, GroupByCosine(image.hierarchical.data(), image.hierarchical_dim,
                                                plane, members, o.tau_hier));
    m->part_ari_of_object[object] = ari;
    sum += ari;
    ++counted;
  }
  if (counted) m->part_ari = sum / counted;
}

// Per object, the mean of its per-view part ARIs, with its category when the scene names it.
std::vector<Stage1ObjectMetrics> PartAriByObject(const Dataset& d,
                                                 const std::vector<Stage1ViewMetrics>& views) {
  std::map<int, Stage1ObjectMetrics> by_object;
  for (const Stage1ViewMetrics& v : views)
    for (const auto& [object, ari] : v.part_ari_of_object) {
      Stage1ObjectMetrics& o = by_object[object];
      o.object = object;
      o.part_ari += ari;
      ++o.views;
    }
  // The names are a courtesy: a scene.json without them (or of another shape) leaves them empty.
  nlohmann::json objects;
  if (!by_object.empty() && fs::exists(d.root / "scene.json")) {
    const nlohmann::json scene = ReadJsonFile(d.root / "scene.json");
    if (scene.is_object() && scene.contains("objects")) objects = scene["objects"];
  }
  std::vector<Stage1ObjectMetrics> out;
  for (auto& [id, o] : by_object) {
    o.part_ari /= o.views;
    if (objects.is_array() && id < static_cast<int>(objects.size()) && objects[id].is_object() &&
        objects[id].contains("category") && objects[id]["category"].is_string())
      o.category = objects[id]["category"].get<std::string>();
    out.push_back(o);
  }
  return out;
}

void WritePreviews(const Dataset& d, const std::vector<int>& views,
                   const std::vector<Stage1Image>& images, const fs::path& previews) {
  std::vector<const float*> instance_maps, hierarchical_maps, alphas;
  for (const Stage1Image& im : images) {
    instance_maps.push_back(im.instance.data());
    hierarchical_maps.push_back(im.hierarchical.data());
    alphas.push_back(im.alpha.ptr<float>());
  }
  const int plane = images[0].rgb.rows * images[0].rgb.cols;
  const FeaturePca instance_pca =
      FitFeaturePca(instance_maps, images[0].instance_dim, plane, alphas);
  const FeaturePca hierarchical_pca =
      FitFeaturePca(hierarchical_maps, images[0].hierarchical_dim, plane, alphas);
  for (size_t i = 0; i < images.size(); ++i) {
    const Stage1Image& im = images[i];
    const View& view = d.views[views[i]];
    WritePng(
        previews / (view.FileStem() + ".png"),
        TileImages(
            {im.rgb, view.rgb,
             ColorizeFeatures(instance_pca, im.instance.data(), im.rgb.rows, im.rgb.cols),
             ColorizeFeatures(hierarchical_pca, im.hierarchical.data(), im.rgb.rows, im.rgb.cols)},
            4));
  }
}

}  // namespace

Stage1EvaluationOptions Stage1EvaluationOptions::FromConfig(const Config& config) {
  Stage1EvaluationOptions o;
  const GroupingOptions grouping = GroupingOptions::FromConfig(config);
  o.tau_ins = grouping.tau_ins;
  o.tau_hier = grouping.tau_hier;
  o.min_object_pixels = static_cast<int>(config.GetInt("stage1.eval_min_object_pixels"));
  return o;
}

double MeanOfScores(const std::vector<double>& values) {
  double sum = 0;
  int n = 0;
  for (const double v : values)
    if (v >= 0) sum += v, ++n;
  return n ? sum / n : -1.0;
}

Stage1Evaluation EvaluateStage1(const Dataset& d, const ParameterStore& store,
                                const Stage1EvaluationOptions& options, const fs::path& previews) {
  const fs::path gt = d.root / "gt";
  const std::vector<int>& views = d.EvaluationViews();
  Stage1Evaluation e;
  std::vector<Stage1Image> images;
  for (int v : views) {
    const View& view = d.views[v];
    Stage1Image image =
        RenderStage1Image(store, ToRasterCamera(view.camera, view.pose), d.background.data(), true);
    Stage1ViewMetrics m;
    m.view = view.name;
    m.psnr = ImagePsnr(image.rgb, view.rgb);
    const fs::path instance_file = gt / (view.name + "_instance.png"),
                   part_file = gt / (view.name + "_part.png");
    if (fs::exists(instance_file) && fs::exists(part_file))
      ScoreGrouping(view, image, instance_file, part_file, options, &m);
    e.views.push_back(m);
    images.push_back(std::move(image));
  }
  std::vector<double> psnr, instance, part;
  for (const Stage1ViewMetrics& m : e.views) {
    psnr.push_back(m.psnr);
    instance.push_back(m.instance_ari);
    part.push_back(m.part_ari);
  }
  e.mean_psnr = MeanOfScores(psnr);
  e.mean_instance_ari = MeanOfScores(instance);
  e.mean_part_ari = MeanOfScores(part);
  e.objects = PartAriByObject(d, e.views);
  if (!previews.empty() && !images.empty()) WritePreviews(d, views, images, previews);
  return e;
}

}  // namespace sg
