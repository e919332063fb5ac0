#include "core/pipeline/stage3.h"

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/io/checkpoint.h"
#include "core/io/file.h"
#include "core/pipeline/run_outputs.h"
#include "core/io/image.h"
#include "core/mask_hierarchy.h"
#include "core/model/language_field.h"
#include "core/progress.h"
#include "core/raster_camera.h"
#include "core/visualize.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

double Since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The language map of a view as PCA colours (fitted on the first view shown).
std::vector<float> PlanarRows(const SuperGWeights& w, const RowMatrix<float>& rendered) {
  const int D = static_cast<int>(rendered.cols()), plane = w.width * w.height;
  std::vector<float> planar(static_cast<size_t>(D) * plane, 0.0f);
  for (int r = 0; r < w.rows(); ++r)
    for (int c = 0; c < D; ++c) planar[static_cast<size_t>(c) * plane + w.pixels[r]] = rendered(r, c);
  return planar;
}

}  // namespace

fs::path Stage3CheckpointPath(const fs::path& run) { return run / "checkpoints" / "stage3.ckpt"; }

LanguageViewTargets BuildLanguageTargets(const Dataset& d, int v, const ParameterStore& stage1,
                                         const SuperGaussians& superg, const Config& config) {
  const View& view = d.views[v];
  const LanguageMasks masks = d.LanguageFor(v);
  MaskHierarchyOptions options;
  options.containment = config.GetDouble("stage1.mask_merge_coverage");
  options.min_patch_pixels = static_cast<int>(config.GetInt("stage1.hier_min_patch_pixels"));
  const MaskHierarchy h = BuildMaskHierarchy(MasksFromLevels(masks), options);
  LanguageViewTargets t;
  t.targets.resize(h.num_instances, masks.features.cols());
  for (int i = 0; i < h.num_instances; ++i) t.targets.row(i) = masks.features.row(h.instance_source[i]).cast<float>();
  const cv::Mat supervised = h.instance_ids >= 0;
  t.weights = RenderSuperGWeights(stage1, superg.superg_of_anchor, superg.num_superg,
                                  ToRasterCamera(view.camera, view.pose), supervised);
  t.target_of_row.resize(t.weights.rows());
  for (int r = 0; r < t.weights.rows(); ++r) t.target_of_row[r] = h.instance_ids.ptr<int>()[t.weights.pixels[r]];
  return t;
}

LanguageProblem BuildLanguageProblem(const Dataset& d, const SuperGaussianRun& run, const Config& config,
                                     double* seconds) {
  if (!d.has_language()) throw Error(d.root, "has no SAM masks with CLIP features (language_features/): stage 3 needs them");
  const auto start = std::chrono::steady_clock::now();
  LanguageProblem p;
  p.num_superg = run.superg.num_superg;
  p.centres = run.superg.centres;
  Progress progress("stage 3: pixel-to-SuperG weights");
  for (size_t k = 0; k < d.train.size(); ++k) {
    LanguageViewTargets t = BuildLanguageTargets(d, d.train[k], run.stage1, run.superg, config);
    if (p.feature_dim == 0) p.feature_dim = static_cast<int>(t.targets.cols());
    if (t.targets.cols() != p.feature_dim)
      throw Error(d.views[d.train[k]].name, "CLIP feature size differs from the other views'");
    if (t.weights.rows() > 0) p.views.push_back(std::move(t));
    progress.Update(static_cast<int>(k + 1), static_cast<int>(d.train.size()));
  }
  if (seconds) *seconds = Since(start);
  return p;
}

Stage3Result TrainStage3(const Dataset& d, const Config& config, const fs::path& run_dir) {
  const auto start = std::chrono::steady_clock::now();
  SuperGaussianRun run;
  LoadSuperGaussianRun(run_dir, &run);
  Stage3Result result;
  result.method = config.GetString("stage3.method");
  std::unique_ptr<LanguageMethod> method = LanguageMethods().Require(result.method, "stage3.method")(config);
  const LanguageProblem problem = BuildLanguageProblem(d, run, config, &result.weights_seconds);
  result.superg = problem.num_superg;
  result.views = static_cast<int>(problem.views.size());
  size_t entries = 0;
  for (const LanguageViewTargets& v : problem.views) {
    result.supervised_pixels += v.weights.rows();
    entries += v.weights.entries();
    result.weights_bytes += static_cast<double>(v.bytes());
  }
  result.entries_per_pixel = result.supervised_pixels ? double(entries) / double(result.supervised_pixels) : 0;

  const auto fit_start = std::chrono::steady_clock::now();
  ParameterStore stage3;
  result.loss = method->Fit(problem, &stage3);
  result.fit_seconds = Since(fit_start);
  std::vector<double> support(problem.num_superg, 0.0);
  for (const LanguageViewTargets& v : problem.views)
    for (size_t k = 0; k < v.weights.entries(); ++k) support[v.weights.superg[k]] += v.weights.weight[k];
  stage3.Add(LanguageField::kSupport, problem.num_superg, 1, support);
  std::vector<double> sorted = support;
  std::sort(sorted.begin(), sorted.end());
  result.support_quartiles = {sorted[sorted.size() / 4], sorted[sorted.size() / 2], sorted[3 * sorted.size() / 4]};
  result.unsupported = static_cast<int>(std::count_if(support.begin(), support.end(), [](double w) { return w < 1; }));
  const TensorView features = stage3.Get(LanguageField::kFeatures);
  if (features.rows != problem.num_superg || features.cols != problem.feature_dim)
    throw Error(result.method, "produced language features of the wrong shape");
  CheckpointInfo info;
  info.stage = 3;
  info.iteration = config.GetInt("stage3.iterations");
  info.metadata["config"] = config.ToYaml();
  info.metadata["method"] = result.method;
  WriteCheckpoint(Stage3CheckpointPath(run_dir), info, stage3);

  // Previews: the language map of the test views (PCA colours shared by all views), beside the image.
  const RowMatrix<float> F = TensorAsFloat(features);
  StagedDirectory out(run_dir / "stage3", true);
  const std::vector<int>& views = d.test.empty() ? d.train : d.test;
  std::vector<std::vector<float>> maps;
  for (int v : views) {
    const View& view = d.views[v];
    const SuperGWeights w = RenderSuperGWeights(run.stage1, run.superg.superg_of_anchor, run.superg.num_superg,
                                                ToRasterCamera(view.camera, view.pose));
    maps.push_back(PlanarRows(w, w.Apply(F)));
  }
  if (!maps.empty()) {
    const int H = d.views[views[0]].camera.height, W = d.views[views[0]].camera.width;
    const FeaturePca pca = FitFeaturePca({maps[0].data()}, problem.feature_dim, H * W);
    for (size_t k = 0; k < views.size(); ++k) {
      const View& view = d.views[views[k]];
      std::string file = view.name;
      std::replace(file.begin(), file.end(), '/', '_');
      WritePng(out.path() / "previews" / (file + ".png"),
               TileImages({view.rgb, ColorizeFeatures(pca, maps[k].data(), view.camera.height, view.camera.width)}, 2));
    }
  }
  result.seconds = Since(start);
  const nlohmann::json metrics{{"method", result.method},
                               {"superg", result.superg},
                               {"views", result.views},
                               {"supervised_pixels", result.supervised_pixels},
                               {"entries_per_pixel", result.entries_per_pixel},
                               {"weights_mb", result.weights_bytes / 1e6},
                               {"weights_seconds", result.weights_seconds},
                               {"fit_seconds", result.fit_seconds},
                               {"seconds", result.seconds},
                               {"loss", result.loss},
                               {"support_quartiles", result.support_quartiles},
                               {"superg_below_one_pixel_of_support", result.unsupported}};
  std::ostringstream md;
  md << std::fixed << std::setprecision(3) << "# Stage 3\n\n`" << result.method << "` language field on "
     << result.superg << " SuperGs from " << result.views << " training views (" << result.supervised_pixels
     << " supervised pixels, " << std::setprecision(2) << result.entries_per_pixel
     << " SuperGs per pixel, weights " << result.weights_bytes / 1e6 << " MB).\n\n| metric | value |\n|---|---|\n"
     << "| mean 1 - cos over training views | " << std::setprecision(4) << result.loss << " |\n"
     << std::setprecision(1) << "| weights rendering (s) | " << result.weights_seconds << " |\n| fitting (s) | "
     << result.fit_seconds << " |\n| stage total (s) | " << result.seconds << " |\n\n"
     << "Previews: image and the rendered language map (first three principal components).\n";
  CommitRunFolder(&out, metrics, "summary.md", md.str(), config);
  return result;
}

}  // namespace sg
