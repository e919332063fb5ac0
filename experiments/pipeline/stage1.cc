#include "experiments/pipeline/stage1.h"

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/eval/feature_grouping.h"
#include "core/io/checkpoint.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/json_file.h"
#include "core/mask_hierarchy.h"
#include "core/model/anchor_growing.h"
#include "core/model/anchor_model.h"
#include "core/model/mlp.h"
#include "core/model/stage1_renderer.h"
#include "core/optim/adam.h"
#include "core/optim/divergence_guard.h"
#include "core/optim/stochastic_driver.h"
#include "core/progress.h"
#include "core/visualize.h"
#include "experiments/pipeline/fit_gaussians.h"
#include "losses/costs/stage1_view_cost.h"
#include "losses/plugins/loss_registry.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

constexpr double kTauIns = 0.8, kTauHier = 0.9;  // paper appendix (SuperG graph thresholds)

std::array<float, 3> Background(const Config& config) {
  const std::vector<double> bg = config.GetDoubleList("scene.background");
  return {float(bg[0]), float(bg[1]), float(bg[2])};
}

std::string CheckpointName(int64_t iteration) {
  std::ostringstream name;
  name << "stage1_" << std::setw(8) << std::setfill('0') << iteration << ".ckpt";
  return name.str();
}

// Scaffold-GS's learning rates (and the paper's for the segmentation decoders), per tensor.
void ConfigureAdam(Adam* adam, const Config& c, double extent, int iterations) {
  AdamSettings base;
  base.eps = 1e-15;  // Scaffold-GS, as 3DGS
  auto decaying = [&](double from, double to) {
    AdamSettings s = base;
    s.lr = {from, to, 0, 1.0, iterations};
    return s;
  };
  auto constant = [&](double lr) { return decaying(lr, lr); };
  adam->Configure(AnchorModel::kOffsets, decaying(c.GetDouble("stage1.lr_offset") * extent,
                                                  c.GetDouble("stage1.lr_offset_final") * extent));
  adam->Configure(AnchorModel::kFeature, constant(c.GetDouble("stage1.lr_anchor_feature")));
  adam->Configure(AnchorModel::kScaling, constant(c.GetDouble("stage1.lr_scaling")));
  adam->Configure(AnchorModel::kSegmentation,
                  constant(c.GetDouble("stage1.lr_segmentation_feature")));
  const double seg = c.GetDouble("stage1.lr_segmentation");
  const std::pair<const char*, AdamSettings> decoders[] = {
      {AnchorModel::kMlpOpacity,
       decaying(c.GetDouble("stage1.lr_mlp_opacity"), c.GetDouble("stage1.lr_mlp_opacity_final"))},
      {AnchorModel::kMlpCov, constant(c.GetDouble("stage1.lr_mlp_cov"))},
      {AnchorModel::kMlpColor,
       decaying(c.GetDouble("stage1.lr_mlp_color"), c.GetDouble("stage1.lr_mlp_color_final"))},
      {AnchorModel::kDecoderInstance,
       decaying(seg, seg * c.GetDouble("stage1.lr_segmentation_final_factor"))},
      {AnchorModel::kDecoderHierarchical,
       decaying(seg, seg * c.GetDouble("stage1.lr_segmentation_final_factor"))}};
  for (const auto& [name, settings] : decoders)
    for (const std::string& t : MlpTensorNames(name)) adam->Configure(t, settings);
}

std::vector<Eigen::Vector3f> InitialPoints(const Dataset& d, const Config& config,
                                           std::mt19937_64& rng) {
  if (!d.seed_points.empty()) return d.seed_points;
  std::uniform_real_distribution<float> u(-1.3f, 1.3f);
  std::vector<Eigen::Vector3f> points(
      static_cast<size_t>(config.GetInt("stage1.random_init_points")));
  for (auto& p : points) p = {u(rng), u(rng), u(rng)};
  std::cerr << "stage 1: the scene has no seed points; anchors start from " << points.size()
            << " random points (stage1.random_init_points)\n";
  return points;
}

void SaveCheckpoint(const fs::path& path, int64_t iteration, const Config& config, double voxel,
                    const ViewSampler& sampler, const std::mt19937_64& grow_rng, const Adam& adam,
                    const ParameterStore& store) {
  CheckpointInfo info;
  info.stage = 1;
  info.iteration = iteration;
  info.metadata["config"] = config.ToYaml();
  std::ostringstream v;
  v << std::setprecision(17) << voxel;
  info.metadata["voxel_size"] = v.str();
  info.metadata["sampler"] = sampler.State();
  info.metadata["grow_rng"] = SaveEngineState(grow_rng);
  info.metadata["adam.iteration"] = std::to_string(adam.iteration());
  for (int t = 0; t < store.NumTensors(); ++t)
    info.metadata["adam.steps." + store.Name(t)] = std::to_string(adam.StepCount(t));
  WriteCheckpoint(path, info, store);
}

const std::string& Meta(const CheckpointInfo& info, const std::string& key, const fs::path& path) {
  const auto it = info.metadata.find(key);
  if (it == info.metadata.end()) throw Error(path, "checkpoint lacks '" + key + "'");
  return it->second;
}

// Labels at the render's size (ground truth is stored at the full image size).
cv::Mat ReadIds(const fs::path& file, int width, int height) {
  cv::Mat ids = ReadLabelImage(file) - 1;
  if (ids.cols != width || ids.rows != height)
    cv::resize(ids, ids, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  return ids;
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

}  // namespace

fs::path Stage1CheckpointPath(const fs::path& run) { return run / "checkpoints" / "stage1.ckpt"; }

fs::path LatestStage1Checkpoint(const fs::path& run) {
  if (fs::exists(Stage1CheckpointPath(run))) return Stage1CheckpointPath(run);
  fs::path latest;
  if (!fs::is_directory(run / "checkpoints")) return latest;
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("stage1_", 0) == 0 && e.path().extension() == ".ckpt" &&
        (latest.empty() || name > latest.filename().string()))
      latest = e.path();
  }
  return latest;
}

Stage1Result TrainStage1(const Dataset& d, const Config& config, const fs::path& run,
                         const Stage1Options& opt) {
  const auto start = std::chrono::steady_clock::now();
  // Every parallel loop of the stage runs in at most stage1.threads workers; results do not
  // depend on the count (each loop combines its partial results in a fixed order).
  std::optional<tbb::global_control> thread_limit;
  if (const int64_t threads = config.GetInt("stage1.threads"); threads > 0)
    thread_limit.emplace(tbb::global_control::max_allowed_parallelism,
                         static_cast<size_t>(threads));
  const int iterations = static_cast<int>(config.GetInt("stage1.iterations"));
  const uint64_t seed = static_cast<uint64_t>(config.GetInt("stage1.seed"));
  const std::array<float, 3> background = Background(config);
  if (d.train.empty()) throw Error(d.root, "no training views");
  for (int v : d.train)
    if (d.views[v].rgb.empty()) throw Error(d.views[v].image_path, "image not loaded");

  // The model: fresh, or exactly as a checkpoint left it.
  ParameterStore store;
  std::mt19937_64 init_rng(seed), grow_rng(seed + 1);
  ViewSampler sampler(seed);
  double voxel = 0;
  int64_t first = 1;
  CheckpointInfo resumed;
  if (!opt.resume.empty()) {
    resumed = ReadCheckpoint(opt.resume, &store);
    if (resumed.stage != 1)
      throw Error(opt.resume, "is a stage-" + std::to_string(resumed.stage) + " checkpoint");
    voxel = std::stod(Meta(resumed, "voxel_size", opt.resume));
    sampler.SetState(Meta(resumed, "sampler", opt.resume));
    LoadEngineState(Meta(resumed, "grow_rng", opt.resume), opt.resume.string(), &grow_rng);
    first = resumed.iteration + 1;
  } else {
    voxel = AnchorModel::Initialize(&store, InitialPoints(d, config, init_rng),
                                    AnchorModelOptions::FromConfig(config), init_rng);
  }
  const AnchorModelOptions sizes = AnchorModel::ReadOptions(store);

  // Loss terms; the mask losses need SAM masks.
  const std::vector<std::unique_ptr<ViewLoss>> losses = MakeStage1Losses(config);
  std::vector<Stage1ViewCost::Term> terms;
  Stage1Result result;
  for (const auto& loss : losses) {
    if (loss->needs_masks() && !d.has_language()) {
      std::cerr << "stage 1: the scene has no SAM masks (language_features/); skipping "
                << loss->name() << "\n";
      continue;
    }
    terms.push_back({loss.get(), loss->weight()});
    result.losses.push_back(loss->name());
  }
  if (terms.empty()) throw Error("stage1.losses", "no loss can be trained on this scene");
  bool needs_masks = false;
  for (const auto& t : terms) needs_masks = needs_masks || t.loss->needs_masks();

  std::vector<std::vector<float>> targets;
  std::vector<MaskHierarchy> hierarchies;
  MaskHierarchyOptions mask_options;
  mask_options.containment = config.GetDouble("stage1.mask_merge_coverage");
  mask_options.min_patch_pixels = static_cast<int>(config.GetInt("stage1.hier_min_patch_pixels"));
  for (int v : d.train) {
    targets.push_back(PlanarFromImage(d.views[v].rgb));
    if (needs_masks)
      hierarchies.push_back(BuildMaskHierarchy(MasksFromLevels(d.LanguageFor(v)), mask_options));
  }

  Adam adam(store);
  ConfigureAdam(&adam, config, CameraExtent(d), iterations);
  if (!opt.resume.empty()) {
    adam.set_iteration(std::stoll(Meta(resumed, "adam.iteration", opt.resume)));
    for (int t = 0; t < store.NumTensors(); ++t)
      adam.SetStepCount(t, std::stoll(Meta(resumed, "adam.steps." + store.Name(t), opt.resume)));
  }

  Stage1ViewCost::Options cost_options;
  cost_options.background = background;
  std::vector<Stage1ViewCost*> costs(d.train.size(), nullptr);
  StochasticDriver driver(store, adam, [&](ceres::Problem&, StochasticDriver& drv) {
    const int n = AnchorModel::Count(store);
    for (size_t k = 0; k < d.train.size(); ++k) {
      const View& view = d.views[d.train[k]];
      costs[k] = new Stage1ViewCost(sizes, n, ToRasterCamera(view.camera, view.pose), &targets[k],
                                    needs_masks ? &hierarchies[k] : nullptr, terms, cost_options);
      drv.AddResidualBlock(static_cast<int>(k), costs[k], nullptr, AnchorModel::TensorNames());
    }
  });
  driver.SetConstant(AnchorModel::kPosition);  // Scaffold-GS keeps anchors in place

  AnchorAdjustOptions adjust;
  adjust.voxel_size = voxel;
  adjust.grad_threshold = config.GetDouble("stage1.densify_grad_threshold");
  adjust.levels = static_cast<int>(config.GetInt("stage1.densify_levels"));
  adjust.min_opacity = config.GetDouble("stage1.prune_min_opacity");
  adjust.min_visits = static_cast<int>(config.GetInt("stage1.prune_min_visits"));
  const int stats_start = static_cast<int>(config.GetInt("stage1.densify_stats_start"));
  const int grow_from = static_cast<int>(config.GetInt("stage1.densify_from"));
  const int grow_until = static_cast<int>(config.GetInt("stage1.densify_until"));
  const int grow_every = static_cast<int>(config.GetInt("stage1.densify_interval"));
  const int checkpoint_every = static_cast<int>(config.GetInt("stage1.checkpoint_every"));
  const fs::path checkpoints = run / "checkpoints";
  fs::create_directories(checkpoints);

  std::vector<int> views(d.train.size());
  for (size_t k = 0; k < views.size(); ++k) views[k] = static_cast<int>(k);
  Progress progress("stage 1");
  double ema = 0, psnr_ema = 0;
  std::vector<double> term_ema(terms.size(), 0.0);
  uint64_t built = store.layout_version();
  DivergenceGuardOptions guard_options;
  guard_options.stage = "stage 1";
  DivergenceGuard guard(store, adam, guard_options);
  for (int64_t it = first; it <= iterations; ++it) {
    const int k = sampler.Next(views);
    guard.BeforeStep(it);
    double loss = 0;
    try {
      loss = driver.Step(k);
    } catch (const NonFiniteError& e) {
      it = guard.Recover(it, e.what()) - 1;
      continue;
    }
    const Stage1ViewCost::Evaluation& e = costs[k]->last();  // valid until the next Rebuild
    const int drawn = e.gaussians;
    const bool fresh = it == first;
    ema = fresh ? loss : 0.4 * loss + 0.6 * ema;
    psnr_ema = fresh ? e.psnr : 0.4 * e.psnr + 0.6 * psnr_ema;
    for (size_t t = 0; t < terms.size(); ++t)
      term_ema[t] = fresh ? e.term_values[t] : 0.4 * e.term_values[t] + 0.6 * term_ema[t];

    if (it < grow_until && it > stats_start) {
      AccumulateAnchorStatistics(&store, {&e.visible_anchors, &e.anchor, &e.slot, &e.opacity,
                                          &e.mean2d_gradient, &e.drawn});
      if (it > grow_from && it % grow_every == 0) AdjustAnchors(&store, adjust, grow_rng);
    }
    if (store.layout_version() != built) {
      driver.Rebuild();
      built = store.layout_version();
    }
    if (opt.show_progress && (it % 10 == 0 || it == iterations)) {
      std::ostringstream detail;
      detail << std::fixed << std::setprecision(4) << "loss " << ema << " (";
      for (size_t t = 0; t < terms.size(); ++t)
        detail << (t ? " " : "") << terms[t].loss->name() << " " << term_ema[t];
      detail << std::setprecision(2) << ") PSNR " << psnr_ema << " anchors "
             << AnchorModel::Count(store) << " Gaussians " << drawn;
      progress.Update(static_cast<int>(it), iterations, detail.str());
    }
    const bool last = it == iterations;
    if ((checkpoint_every > 0 && it % checkpoint_every == 0) || last || it == opt.stop_after)
      SaveCheckpoint(last ? Stage1CheckpointPath(run) : checkpoints / CheckpointName(it), it,
                     config, voxel, sampler, grow_rng, adam, store);
    if (it == opt.stop_after && !last) {
      result.stopped_early = true;
      result.iterations = static_cast<int>(it);
      return result;
    }
  }
  if (first > iterations)
    SaveCheckpoint(Stage1CheckpointPath(run), iterations, config, voxel, sampler, grow_rng, adam,
                   store);

  result.iterations = iterations;
  result.anchors = AnchorModel::Count(store);
  result.voxel_size = voxel;
  const double train_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // Outputs: metrics, summary and previews, in a folder that appears complete.
  StagedDirectory out(run / "stage1", true);
  result.views = EvaluateStage1(d, store, config, out.path() / "previews");
  auto mean = [&](double Stage1ViewMetrics::*field) {
    double sum = 0;
    int n = 0;
    for (const auto& v : result.views)
      if (v.*field >= 0) sum += v.*field, ++n;
    return n ? sum / n : -1.0;
  };
  result.mean_psnr = mean(&Stage1ViewMetrics::psnr);
  result.mean_instance_ari = mean(&Stage1ViewMetrics::instance_ari);
  result.mean_part_ari = mean(&Stage1ViewMetrics::part_ari);
  result.objects = PartAriByObject(d, result.views);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::json per_view = nlohmann::json::array();
  std::ostringstream md;
  md << std::fixed << std::setprecision(3) << "# Stage 1\n\n"
     << iterations << " iterations in " << std::setprecision(1) << train_seconds << " s; "
     << result.anchors << " anchors (voxel " << std::setprecision(4) << voxel << "); losses: ";
  for (size_t t = 0; t < result.losses.size(); ++t) md << (t ? ", " : "") << result.losses[t];
  md << "\n\n| test view | PSNR (dB) | instance ARI | part ARI |\n|---|---|---|---|\n";
  auto cell = [](double v) {
    std::ostringstream s;
    if (v < 0)
      s << "n/a";
    else
      s << std::fixed << std::setprecision(3) << v;
    return s.str();
  };
  for (const auto& v : result.views) {
    per_view.push_back({{"view", v.view},
                        {"psnr", v.psnr},
                        {"instance_ari", v.instance_ari},
                        {"part_ari", v.part_ari}});
    md << "| " << v.view << " | " << std::setprecision(2) << v.psnr << " | " << cell(v.instance_ari)
       << " | " << cell(v.part_ari) << " |\n";
  }
  md << "| **mean** | " << std::setprecision(2) << result.mean_psnr << " | "
     << cell(result.mean_instance_ari) << " | " << cell(result.mean_part_ari)
     << " |\n\nInstance ARI: test-view pixels grouped by instance-feature cosine > 0.8 "
     << "against the ground-truth objects. Part ARI: within each object with parts, pixels grouped "
        "by "
     << "hierarchical-feature cosine > 0.9 against its parts. Previews in previews/: render, "
        "image, "
     << "instance and hierarchical features (PCA colours).\n";
  nlohmann::json per_object = nlohmann::json::array();
  if (!result.objects.empty()) md << "\n| object | test views | part ARI |\n|---|---|---|\n";
  for (const Stage1ObjectMetrics& o : result.objects) {
    per_object.push_back({{"object", o.object},
                          {"category", o.category},
                          {"views", o.views},
                          {"part_ari", o.part_ari}});
    md << "| " << o.object << (o.category.empty() ? "" : " " + o.category) << " | " << o.views
       << " | " << cell(o.part_ari) << " |\n";
  }
  const nlohmann::json metrics{{"iterations", iterations},
                               {"anchors", result.anchors},
                               {"voxel_size", voxel},
                               {"train_seconds", train_seconds},
                               {"losses", result.losses},
                               {"mean_psnr", result.mean_psnr},
                               {"mean_instance_ari", result.mean_instance_ari},
                               {"mean_part_ari", result.mean_part_ari},
                               {"views", per_view},
                               {"objects", per_object}};
  WriteFileAtomic(out.path() / "metrics.json", metrics.dump(2) + "\n");
  WriteFileAtomic(out.path() / "summary.md", md.str());
  out.Commit();
  return result;
}

std::vector<Stage1ViewMetrics> EvaluateStage1(const Dataset& d, const ParameterStore& store,
                                              const Config& config, const fs::path& previews) {
  const std::array<float, 3> background = Background(config);
  const fs::path gt = d.root / "gt";
  const std::vector<int>& views = d.test.empty() ? d.train : d.test;
  std::vector<Stage1ViewMetrics> metrics;
  std::vector<Stage1Image> images;
  for (int v : views) {
    const View& view = d.views[v];
    Stage1Image image =
        RenderStage1Image(store, ToRasterCamera(view.camera, view.pose), background.data(), true);
    Stage1ViewMetrics m;
    m.view = view.name;
    m.psnr = ImagePsnr(image.rgb, view.rgb);
    const fs::path instance_file = gt / (view.name + "_instance.png"),
                   part_file = gt / (view.name + "_part.png");
    if (fs::exists(instance_file) && fs::exists(part_file)) {
      const int W = view.camera.width, H = view.camera.height, plane = W * H;
      const cv::Mat objects = ReadIds(instance_file, W, H), parts = ReadIds(part_file, W, H);
      std::vector<int> pixels, truth;
      std::map<int, std::vector<int>> of_object;
      for (int p = 0; p < plane; ++p) {
        const int o = objects.ptr<int>()[p];
        if (o < 0) continue;
        pixels.push_back(p);
        truth.push_back(o);
        of_object[o].push_back(p);
      }
      if (!pixels.empty())
        m.instance_ari = AdjustedRandIndex(
            truth,
            GroupByCosine(image.instance.data(), image.instance_dim, plane, pixels, kTauIns));
      double sum = 0;
      int counted = 0;
      for (const auto& [o, members] : of_object) {
        std::vector<int> labels;
        std::set<int> distinct;
        for (int p : members) {
          labels.push_back(parts.ptr<int>()[p] + 1);  // 0: the object's body outside its parts
          distinct.insert(labels.back());
        }
        if (distinct.size() < 2 || members.size() < 20) continue;
        const double ari = AdjustedRandIndex(
            labels, GroupByCosine(image.hierarchical.data(), image.hierarchical_dim, plane, members,
                                  kTauHier));
        m.part_ari_of_object[o] = ari;
        sum += ari;
        ++counted;
      }
      if (counted) m.part_ari = sum / counted;
    }
    metrics.push_back(m);
    images.push_back(std::move(image));
  }
  if (previews.empty() || images.empty()) return metrics;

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
    std::string file = view.name;
    std::replace(file.begin(), file.end(), '/', '_');
    WritePng(
        previews / (file + ".png"),
        TileImages(
            {im.rgb, view.rgb,
             ColorizeFeatures(instance_pca, im.instance.data(), im.rgb.rows, im.rgb.cols),
             ColorizeFeatures(hierarchical_pca, im.hierarchical.data(), im.rgb.rows, im.rgb.cols)},
            4));
  }
  return metrics;
}

}  // namespace sg
