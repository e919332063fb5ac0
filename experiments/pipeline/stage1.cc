#include "experiments/pipeline/stage1.h"

#include <tbb/global_control.h>

#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/io/image.h"
#include "core/model/anchor_growing.h"
#include "core/model/anchor_model.h"
#include "core/model/mlp.h"
#include "core/model/random_init.h"
#include "core/optim/adam.h"
#include "core/optim/training_loop.h"
#include "core/raster_camera.h"
#include "experiments/pipeline/phase_report.h"
#include "experiments/pipeline/run_folder.h"
#include "losses/plugins/loss_registry.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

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
  const double seg_final = seg * c.GetDouble("stage1.lr_segmentation_final_factor");
  const std::pair<const char*, AdamSettings> decoders[] = {
      {AnchorModel::kMlpOpacity,
       decaying(c.GetDouble("stage1.lr_mlp_opacity"), c.GetDouble("stage1.lr_mlp_opacity_final"))},
      {AnchorModel::kMlpCov, constant(c.GetDouble("stage1.lr_mlp_cov"))},
      {AnchorModel::kMlpColor,
       decaying(c.GetDouble("stage1.lr_mlp_color"), c.GetDouble("stage1.lr_mlp_color_final"))},
      {AnchorModel::kDecoderInstance, decaying(seg, seg_final)},
      {AnchorModel::kDecoderHierarchical, decaying(seg, seg_final)}};
  for (const auto& [name, settings] : decoders)
    for (const std::string& t : MlpTensorNames(name)) adam->Configure(t, settings);
}

// The scene's seed points, or random points in 3DGS's cube for scenes without any.
std::vector<Eigen::Vector3f> InitialPoints(const Dataset& d, const Config& config,
                                           std::mt19937_64& rng) {
  if (!d.seed_points.empty()) return d.seed_points;
  std::uniform_real_distribution<float> u(-kRandomInitHalfExtent, kRandomInitHalfExtent);
  std::vector<Eigen::Vector3f> points(
      static_cast<size_t>(config.GetInt("stage1.random_init_points")));
  for (auto& p : points) p = {u(rng), u(rng), u(rng)};
  std::cerr << "stage 1: the scene has no seed points; anchors start from " << points.size()
            << " random points (stage1.random_init_points)\n";
  return points;
}

// A fresh model, or exactly the state a checkpoint left.
void InitialState(const Dataset& d, const Config& config, const fs::path& resume,
                  Stage1State* out) {
  if (!resume.empty()) return ReadStage1Checkpoint(resume, out);
  const uint64_t seed = static_cast<uint64_t>(config.GetInt("stage1.seed"));
  Stage1State& state = *out;
  std::mt19937_64 init_rng(seed);
  state.grow_rng.seed(seed + 1);
  state.sampler = ViewSampler(seed);
  state.voxel_size = AnchorModel::Initialize(&state.store, InitialPoints(d, config, init_rng),
                                             AnchorModelOptions::FromConfig(config), init_rng);
}

// Scaffold-GS's growing schedule: statistics from densify_stats_start, growing every
// densify_interval iterations after densify_from, both until densify_until.
struct GrowingSchedule {
  int stats_start, from, until, every;
  static GrowingSchedule FromConfig(const Config& c) {
    return {static_cast<int>(c.GetInt("stage1.densify_stats_start")),
            static_cast<int>(c.GetInt("stage1.densify_from")),
            static_cast<int>(c.GetInt("stage1.densify_until")),
            static_cast<int>(c.GetInt("stage1.densify_interval"))};
  }
};

nlohmann::json Stage1Metrics(const Stage1Result& r) {
  nlohmann::json per_view = nlohmann::json::array(), per_object = nlohmann::json::array();
  for (const Stage1ViewMetrics& v : r.evaluation.views)
    per_view.push_back({{"view", v.view},
                        {"psnr", v.psnr},
                        {"instance_ari", v.instance_ari},
                        {"part_ari", v.part_ari}});
  for (const Stage1ObjectMetrics& o : r.evaluation.objects)
    per_object.push_back({{"object", o.object},
                          {"category", o.category},
                          {"views", o.views},
                          {"part_ari", o.part_ari}});
  nlohmann::json final_loss{{"total", r.final_loss}};
  for (const auto& [name, value] : r.final_terms) final_loss[name] = value;
  return {{"iterations", r.iterations},
          {"anchors", r.anchors},
          {"voxel_size", r.voxel_size},
          {"train_seconds", r.train_seconds},
          {"losses", r.losses},
          {"final_loss", final_loss},
          {"mean_psnr", r.evaluation.mean_psnr},
          {"mean_instance_ari", r.evaluation.mean_instance_ari},
          {"mean_part_ari", r.evaluation.mean_part_ari},
          {"views", per_view},
          {"objects", per_object},
          {"phase_ms_per_step", PhaseMetrics(r.phases, r.profiled_steps)},
          {"peak_rss_mb", PeakResidentMb()}};
}

Document Stage1Summary(const Stage1Result& r, const Stage1EvaluationOptions& eval) {
  std::string losses;
  for (const std::string& l : r.losses) losses += (losses.empty() ? "" : ", ") + l;
  Document doc("Stage 1");
  doc.Text(std::to_string(r.iterations) + " iterations in " + Fixed(r.train_seconds, 1) + " s; " +
           std::to_string(r.anchors) + " anchors (voxel " + Fixed(r.voxel_size, 4) +
           "); losses: " + losses);
  std::vector<Document::Row> rows;
  for (const Stage1ViewMetrics& v : r.evaluation.views)
    rows.push_back({v.view, Fixed(v.psnr, 2), Score(v.instance_ari), Score(v.part_ari)});
  rows.push_back({"**mean**", Fixed(r.evaluation.mean_psnr, 2),
                  Score(r.evaluation.mean_instance_ari), Score(r.evaluation.mean_part_ari)});
  doc.Table({"test view", "PSNR (dB)", "instance ARI", "part ARI"}, rows);
  doc.Text("Instance ARI: test-view pixels grouped by instance-feature cosine > " +
           Fixed(eval.tau_ins, 2) +
           " against the ground-truth objects. Part ARI: within each object with parts, pixels "
           "grouped by hierarchical-feature cosine > " +
           Fixed(eval.tau_hier, 2) +
           " against its parts. Previews in previews/: render, image, instance and hierarchical "
           "features (PCA colours).");
  if (!r.evaluation.objects.empty()) {
    std::vector<Document::Row> objects;
    for (const Stage1ObjectMetrics& o : r.evaluation.objects)
      objects.push_back({std::to_string(o.object) + (o.category.empty() ? "" : " " + o.category),
                         std::to_string(o.views), Score(o.part_ari)});
    doc.Table({"object", "test views", "part ARI"}, objects);
  }
  AddPhaseTable(r.phases, r.profiled_steps, &doc);
  return doc;
}

}  // namespace

Stage1Inputs PrepareStage1(const Dataset& d, const Config& config) {
  if (d.train.empty()) throw Error(d.root, "no training views");
  for (int v : d.train)
    if (d.views[v].rgb.empty()) throw Error(d.views[v].image_path, "image not loaded");
  Stage1Inputs in;
  in.dataset = &d;
  in.losses = MakeStage1Losses(config);
  for (const auto& loss : in.losses) {
    if (loss->needs_masks() && !d.has_language()) {
      std::cerr << "stage 1: the scene has no SAM masks (language_features/); skipping "
                << loss->name() << "\n";
      continue;
    }
    in.terms.push_back({loss.get(), loss->weight()});
    in.needs_masks = in.needs_masks || loss->needs_masks();
  }
  if (in.terms.empty()) throw Error("stage1.losses", "no loss can be trained on this scene");
  const MaskHierarchyOptions hierarchy = MaskHierarchyOptions::FromConfig(config);
  for (int v : d.train) {
    in.targets.push_back(PlanarFromImage(d.views[v].rgb));
    if (in.needs_masks)
      in.hierarchies.push_back(BuildMaskHierarchy(MasksFromLevels(d.LanguageFor(v)), hierarchy));
  }
  return in;
}

Stage1Result TrainStage1(const Dataset& d, const Config& config, const fs::path& run,
                         const Stage1Options& options) {
  return TrainStage1(PrepareStage1(d, config), config, run, options);
}

Stage1Result TrainStage1(const Stage1Inputs& in, const Config& config, const fs::path& run,
                         const Stage1Options& opt) {
  const auto start = std::chrono::steady_clock::now();
  const Dataset& d = *in.dataset;
  // Every parallel loop of the stage runs in at most stage1.threads workers; results do not
  // depend on the count (each loop combines its partial results in a fixed order).
  std::optional<tbb::global_control> thread_limit;
  if (const int64_t threads = config.GetInt("stage1.threads"); threads > 0)
    thread_limit.emplace(tbb::global_control::max_allowed_parallelism,
                         static_cast<size_t>(threads));
  const int iterations = static_cast<int>(config.GetInt("stage1.iterations"));

  Stage1State state;
  InitialState(d, config, opt.resume, &state);
  ParameterStore& store = state.store;
  const AnchorModelOptions sizes = AnchorModel::ReadOptions(store);
  Adam adam(store);
  ConfigureAdam(&adam, config, CameraExtent(d), iterations);
  if (!opt.resume.empty()) ResumeAdam(state, opt.resume, &adam);

  Stage1ViewCost::Options cost_options;
  cost_options.background = {d.background[0], d.background[1], d.background[2]};
  cost_options.feature_pixels = config.GetInt("stage1.contrastive_pixels");
  std::vector<Stage1ViewCost*> costs(d.train.size(), nullptr);
  StochasticDriver driver(store, adam, [&](ceres::Problem&, StochasticDriver& drv) {
    const int n = AnchorModel::Count(store);
    for (size_t k = 0; k < d.train.size(); ++k) {
      const View& view = d.views[d.train[k]];
      costs[k] =
          new Stage1ViewCost(sizes, n, ToRasterCamera(view.camera, view.pose), &in.targets[k],
                             in.needs_masks ? &in.hierarchies[k] : nullptr, in.terms, cost_options);
      drv.AddResidualBlock(static_cast<int>(k), costs[k], nullptr, AnchorModel::TensorNames());
    }
  });
  driver.SetConstant(AnchorModel::kPosition);  // Scaffold-GS keeps anchors in place

  const AnchorAdjustOptions adjust = AnchorAdjustOptions::FromConfig(config, state.voxel_size);
  const GrowingSchedule growing = GrowingSchedule::FromConfig(config);
  TrainingLoopOptions loop;
  loop.stage = "stage 1";
  loop.iterations = iterations;
  loop.first_iteration = state.first_iteration;
  loop.show_progress = opt.show_progress;
  loop.checkpoint_every = static_cast<int>(config.GetInt("stage1.checkpoint_every"));
  loop.stop_after = opt.stop_after;
  TrainingHooks hooks;
  for (const Stage1ViewCost::Term& t : in.terms) hooks.tracked.push_back({t.loss->name(), true});
  hooks.tracked.push_back({"PSNR", false, 2});
  hooks.before_step = [&](int64_t it) {
    for (Stage1ViewCost* cost : costs) cost->set_step(it);
  };
  int drawn = 0;  // Gaussians drawn in the last step
  hooks.values = [&](int view) {
    const Stage1ViewCost::Evaluation& e = costs[view]->last();
    std::vector<double> values(e.term_values.begin(), e.term_values.end());
    values.push_back(e.psnr);
    drawn = e.gaussians;
    return values;
  };
  hooks.after_step = [&](int64_t it, int view) {
    if (it >= growing.until || it <= growing.stats_start) return;
    const Stage1ViewCost::Evaluation& e = costs[view]->last();  // valid until the next Rebuild
    AccumulateAnchorStatistics(
        &store, {&e.visible_anchors, &e.anchor, &e.slot, &e.opacity, &e.mean2d_gradient, &e.drawn});
    if (it > growing.from && it % growing.every == 0) AdjustAnchors(&store, adjust, state.grow_rng);
  };
  hooks.detail = [&] {
    return "anchors " + std::to_string(AnchorModel::Count(store)) + " Gaussians " +
           std::to_string(drawn);
  };
  fs::create_directories(run / "checkpoints");
  const int keep = static_cast<int>(config.GetInt("stage1.keep_checkpoints"));
  hooks.checkpoint = [&](int64_t it, bool final) {
    const fs::path path =
        final ? Stage1CheckpointPath(run) : IntermediateCheckpointPath(run, 1, it);
    SaveStage1Checkpoint(path, it, config, state, adam);
    if (final) return;
    PruneIntermediateCheckpoints(run, 1, keep);
    if (opt.show_progress)
      std::cerr << "stage 1: checkpoint " << path.filename().string() << " ("
                << Fixed(static_cast<double>(fs::file_size(path)) / 1e6, 1) << " MB)\n";
  };
  const TrainingResult trained = Train(driver, state.sampler, loop, hooks);

  Stage1Result result;
  result.iterations = static_cast<int>(trained.iterations);
  result.phases = trained.phases;
  result.profiled_steps = trained.profiled_steps;
  for (const Stage1ViewCost::Term& t : in.terms) result.losses.push_back(t.loss->name());
  if (trained.stopped_early) {
    result.stopped_early = true;
    return result;
  }
  result.anchors = AnchorModel::Count(store);
  result.voxel_size = state.voxel_size;
  result.final_loss = trained.ema_loss;
  for (size_t t = 0; t < in.terms.size(); ++t)
    result.final_terms[result.losses[t]] = trained.ema_values[t];
  result.train_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  StageFolder out(run / "stage1");
  const Stage1EvaluationOptions eval = Stage1EvaluationOptions::FromConfig(config);
  result.evaluation = EvaluateStage1(d, store, eval, out.path() / "previews");
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.Commit(Stage1Metrics(result), Stage1Summary(result, eval), "summary.md", config);
  return result;
}

}  // namespace sg
