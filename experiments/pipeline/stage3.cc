#include "experiments/pipeline/stage3.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/io/checkpoint.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/mask_hierarchy.h"
#include "core/model/language_field.h"
#include "core/optim/training_loop.h"
#include "core/progress.h"
#include "core/raster_camera.h"
#include "core/visualize.h"
#include "experiments/pipeline/phase_report.h"
#include "experiments/pipeline/run_folder.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

double Since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

fs::path Stage3CheckpointPath(const fs::path& run) { return CheckpointPath(run, 3); }

void ChooseAssociation(const std::string& mode, SuperGSet* superg) {
  if (mode != "soft" && mode != "hard")
    throw Error("stage3.association", "must be soft or hard, got '" + mode + "'");
  if (mode == "soft") return;
  superg->association = AnchorAssociation::Hard(superg->superg_of_anchor);
  superg->soft = false;
}

LanguageViewTargets BuildLanguageTargets(const Dataset& d, int v, const ParameterStore& stage1,
                                         const SuperGSet& superg, const Config& config) {
  const View& view = d.views[v];
  const LanguageMasks masks = d.LanguageFor(v);
  const MaskHierarchy h =
      BuildMaskHierarchy(MasksFromLevels(masks), MaskHierarchyOptions::FromConfig(config));
  LanguageViewTargets t;
  t.targets.resize(h.num_instances, masks.features.cols());
  for (int i = 0; i < h.num_instances; ++i)
    t.targets.row(i) = masks.features.row(h.instance_source[i]).cast<float>();
  const cv::Mat supervised = h.instance_ids >= 0;
  t.weights = RenderSuperGWeights(stage1, superg.association, superg.num_superg,
                                  ToRasterCamera(view.camera, view.pose), supervised);
  t.target_of_row.resize(t.weights.rows());
  for (int r = 0; r < t.weights.rows(); ++r)
    t.target_of_row[r] = h.instance_ids.ptr<int>()[t.weights.pixels[r]];
  return t;
}

LanguageProblem BuildLanguageProblem(const Dataset& d, const SuperGRun& run, const Config& config,
                                     double* seconds) {
  if (!d.has_language())
    throw Error(d.root,
                "has no SAM masks with CLIP features (language_features/): stage 3 needs them");
  const auto start = std::chrono::steady_clock::now();
  LanguageProblem p;
  p.num_superg = run.superg.num_superg;
  p.centres = run.superg.centres;
  // Views in parallel as well as tiles within a view: a single view leaves cores idle in the
  // serial parts of rendering (projection, sorting).
  const int n = static_cast<int>(d.train.size());
  std::vector<LanguageViewTargets> views(n);
  Progress progress("stage 3: pixel-to-SuperG weights");
  std::mutex progress_mutex;
  int done = 0;
  tbb::parallel_for(0, n, [&](int k) {
    views[k] = BuildLanguageTargets(d, d.train[k], run.stage1, run.superg, config);
    const std::lock_guard<std::mutex> lock(progress_mutex);
    progress.Update(++done, n);
  });
  for (int k = 0; k < n; ++k) {
    if (p.feature_dim == 0) p.feature_dim = static_cast<int>(views[k].targets.cols());
    if (views[k].targets.cols() != p.feature_dim)
      throw Error(d.views[d.train[k]].name, "CLIP feature size differs from the other views'");
    if (views[k].weights.rows() > 0) p.views.push_back(std::move(views[k]));
  }
  if (seconds) *seconds = Since(start);
  return p;
}

Stage3Result TrainStage3(const Dataset& d, const Config& config, const fs::path& run_dir,
                         const StageRunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  Stage3Result result;
  result.method = config.GetString("stage3.method");
  std::unique_ptr<LanguageMethod> method =
      LanguageMethods().Require(result.method, "stage3.method")(config);
  method->SetCheckpoints(StageLoopCheckpoints(run_dir, 3, config, options));
  SuperGRun run;
  LoadSuperGRun(run_dir, &run);
  const std::string association = config.GetString("stage3.association");
  ChooseAssociation(association, &run.superg);
  result.association = run.superg.soft ? "soft" : "hard";
  if (association != result.association)
    std::cout << "stage 3: checkpoint 2 holds no soft association (clustering '"
              << config.GetString("stage2.clustering")
              << "' only assigns, or an older build wrote it); the language map uses the hard "
                 "assignment\n";
  const LanguageProblem problem = BuildLanguageProblem(d, run, config, &result.weights_seconds);
  result.superg = problem.num_superg;
  result.views = static_cast<int>(problem.views.size());
  size_t entries = 0;
  for (const LanguageViewTargets& v : problem.views) {
    result.supervised_pixels += v.weights.rows();
    entries += v.weights.entries();
    result.weights_bytes += static_cast<double>(v.bytes());
  }
  result.entries_per_pixel =
      result.supervised_pixels ? double(entries) / double(result.supervised_pixels) : 0;

  const auto fit_start = std::chrono::steady_clock::now();
  ParameterStore stage3;
  PhaseProfile phases;  // of the training steps of a learned field
  std::optional<ActivePhaseProfile> profiling(&phases);
  result.loss = method->Fit(problem, &stage3);
  profiling.reset();
  if (options.stopped_early(config.GetInt("stage3.iterations"))) {
    result.stopped_early = true;
    return result;
  }
  const int64_t steps = phases.Calls(kTrainingStepPhase);
  result.fit_seconds = Since(fit_start);
  for (const auto& [key, value] : method->Diagnostics()) result.method_details[key] = value;
  std::vector<double> support(problem.num_superg, 0.0);
  for (const LanguageViewTargets& v : problem.views)
    for (size_t k = 0; k < v.weights.entries(); ++k)
      support[v.weights.superg[k]] += v.weights.weight[k];
  stage3.Add(LanguageField::kSupport, problem.num_superg, 1, support);
  std::vector<double> sorted = support;
  std::sort(sorted.begin(), sorted.end());
  result.support_quartiles = {sorted[sorted.size() / 4], sorted[sorted.size() / 2],
                              sorted[3 * sorted.size() / 4]};
  result.unsupported = static_cast<int>(
      std::count_if(support.begin(), support.end(), [](double w) { return w < 1; }));
  const TensorView features = stage3.Get(LanguageField::kFeatures);
  if (features.rows != problem.num_superg || features.cols != problem.feature_dim)
    throw Error(result.method, "produced language features of the wrong shape");
  CheckpointInfo info = StageCheckpointInfo(3, config.GetInt("stage3.iterations"), config);
  info.metadata["method"] = result.method;
  info.metadata["association"] = result.association;
  WriteCheckpoint(Stage3CheckpointPath(run_dir), info, stage3);

  // Previews: the language field in colour, beside the image. The first three principal
  // components of the SuperG features give each SuperG a colour, blended into the views with W
  // (three channels instead of 512).
  const RowMatrix<float> F = TensorAsFloat(features);
  const RowMatrix<float> planar = F.transpose();  // D x S, the planar layout FitFeaturePca reads
  const FeaturePca pca = FitFeaturePca({planar.data()}, problem.feature_dim, problem.num_superg);
  const cv::Mat superg_rgb = ColorizeFeatures(pca, planar.data(), 1, problem.num_superg);
  RowMatrix<float> colours(problem.num_superg, 3);
  for (int j = 0; j < problem.num_superg; ++j)
    for (int c = 0; c < 3; ++c) colours(j, c) = superg_rgb.at<cv::Vec3f>(0, j)[c];
  StageFolder out(run_dir / "stage3");
  for (int v : d.EvaluationViews()) {
    const View& view = d.views[v];
    const SuperGWeights w =
        RenderSuperGWeights(run.stage1, run.superg.association, run.superg.num_superg,
                            ToRasterCamera(view.camera, view.pose));
    const RowMatrix<float> rendered = w.Apply(colours);
    cv::Mat image(view.camera.height, view.camera.width, CV_32FC3, cv::Scalar::all(0));
    for (int r = 0; r < w.rows(); ++r)
      image.at<cv::Vec3f>(w.pixels[r] / w.width, w.pixels[r] % w.width) =
          cv::Vec3f(rendered(r, 0), rendered(r, 1), rendered(r, 2));
    WritePng(out.Preview(view), TileImages({view.rgb, image}, 2));
  }
  result.seconds = Since(start);
  const nlohmann::json metrics{{"method", result.method},
                               {"association", result.association},
                               {"superg", result.superg},
                               {"views", result.views},
                               {"supervised_pixels", result.supervised_pixels},
                               {"entries_per_pixel", result.entries_per_pixel},
                               {"weights_mb", result.weights_bytes / 1e6},
                               {"weights_seconds", result.weights_seconds},
                               {"fit_seconds", result.fit_seconds},
                               {"seconds", result.seconds},
                               {"loss", result.loss},
                               {"method_details", result.method_details},
                               {"support_quartiles", result.support_quartiles},
                               {"superg_below_one_pixel_of_support", result.unsupported},
                               {"phase_ms_per_step", PhaseMetrics(phases, steps)},
                               {"peak_rss_mb", PeakResidentMb()}};
  Document summary("Stage 3");
  summary.Text("`" + result.method + "` language field on " + std::to_string(result.superg) +
               " SuperGs (" + result.association + " association) from " +
               std::to_string(result.views) + " training views (" +
               std::to_string(result.supervised_pixels) + " supervised pixels, " +
               Fixed(result.entries_per_pixel, 2) + " SuperGs per pixel, weights " +
               Fixed(result.weights_bytes / 1e6, 2) + " MB).");
  summary.Table({"metric", "value"}, {{"mean 1 - cos over training views", Fixed(result.loss, 4)},
                                      {"weights rendering (s)", Fixed(result.weights_seconds, 1)},
                                      {"fitting (s)", Fixed(result.fit_seconds, 1)},
                                      {"stage total (s)", Fixed(result.seconds, 1)}});
  summary.Text(
      "Previews: image and the language field (first three principal components of the SuperG "
      "features).");
  AddPhaseTable(phases, steps, &summary);
  out.Commit(metrics, summary, "summary.md", config);
  return result;
}

}  // namespace sg
