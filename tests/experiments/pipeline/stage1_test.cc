#include "experiments/pipeline/stage1.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/io/checkpoint.h"
#include "core/io/file.h"
#include "core/model/anchor_model.h"
#include "core/synthetic/scene_writer.h"
#include "losses/plugins/loss_registry.h"
#include "tests/checkpoint_files.h"
#include "tests/expect_error.h"
#include "tests/short_stage1.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

// The tiny synthetic scene, generated once for the suite.
class Stage1Test : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = testing::MakeTempDir("stage1");
    synthetic::SynthOptions synth;
    synth.preset = "tiny";
    synth.seed = 2;
    synthetic::GenerateSyntheticScene(root_ / "scene", synth);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  static Config ShortRun(int iterations) { return testing::ShortStage1(iterations); }
  static Stage1Options Quiet() {
    Stage1Options o;
    o.show_progress = false;
    return o;
  }

  static fs::path root_;
};
fs::path Stage1Test::root_;

TEST_F(Stage1Test, TrainsWritesOutputsAndGrowsAnchors) {
  const Dataset d = LoadDataset(root_ / "scene");
  const fs::path run = root_ / "run_outputs";
  const Stage1Result result = TrainStage1(d, ShortRun(40), run, Quiet());
  const Stage1Evaluation& r = result.evaluation;
  EXPECT_EQ(result.iterations, 40);
  EXPECT_EQ(result.losses, (std::vector<std::string>{"photometric", "instance_contrastive",
                                                     "hierarchical_contrastive"}));
  ASSERT_EQ(r.views.size(), d.test.size());
  EXPECT_GT(r.mean_psnr, 12.0);
  EXPECT_GE(r.mean_instance_ari, -1.0);  // measured (the tiny scene has ground truth)
  EXPECT_NE(r.mean_instance_ari, -1.0);
  EXPECT_TRUE(fs::exists(Stage1CheckpointPath(run)));
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "stage1_00000010.ckpt"));
  EXPECT_TRUE(fs::exists(run / "stage1" / "summary.md"));
  EXPECT_TRUE(fs::exists(run / "stage1" / "config.yaml"));
  for (const auto& v : r.views)
    EXPECT_TRUE(fs::exists(run / "stage1" / "previews" / (v.view + ".png"))) << v.view;
  const nlohmann::json metrics =
      nlohmann::json::parse(ReadFileBytes(run / "stage1" / "metrics.json"));
  EXPECT_NEAR(metrics["mean_psnr"].get<double>(), r.mean_psnr, 1e-9);
  // Each trained loss's final (smoothed, unweighted) value, and the total.
  for (const std::string& loss : result.losses) {
    ASSERT_TRUE(metrics["final_loss"].contains(loss)) << loss;
    EXPECT_EQ(metrics["final_loss"][loss].get<double>(), result.final_terms.at(loss)) << loss;
    EXPECT_GT(result.final_terms.at(loss), 0.0) << loss;
  }
  EXPECT_EQ(metrics["final_loss"]["total"].get<double>(), result.final_loss);
  // Time per step by phase: every step profiled, the named phases of a stage-1 step present, and
  // the total their sum.
  const nlohmann::json& phases = metrics["phase_ms_per_step"];
  EXPECT_EQ(phases["steps"].get<int>(), result.iterations);
  double phase_sum = 0;
  for (const char* phase : {"decode (anchor selection, MLPs)", "rasterize forward",
                            "rasterize backward", "decoder backward", "Adam", "loss photometric"}) {
    ASSERT_TRUE(phases.contains(phase)) << phase;
    EXPECT_GT(phases[phase].get<double>(), 0.0) << phase;
  }
  for (const auto& [name, value] : phases.items())
    if (name != "steps" && name != "total") phase_sum += value.get<double>();
  EXPECT_NEAR(phases["total"].get<double>(), phase_sum, 1e-6 * phase_sum);
  EXPECT_GT(metrics["peak_rss_mb"].get<double>(), 0.0);
  // Per object, the part ARI is the mean over the views that score it, named from scene.json.
  ASSERT_FALSE(r.objects.empty());
  ASSERT_EQ(metrics["objects"].size(), r.objects.size());
  for (const Stage1ObjectMetrics& o : r.objects) {
    double sum = 0;
    int views = 0;
    for (const auto& v : r.views)
      if (const auto it = v.part_ari_of_object.find(o.object); it != v.part_ari_of_object.end())
        sum += it->second, ++views;
    EXPECT_EQ(o.views, views) << o.object;
    EXPECT_NEAR(o.part_ari, sum / views, 1e-12) << o.object;
    EXPECT_FALSE(o.category.empty()) << o.object;
  }

  // Growing ran: the final model has anchors the voxelised seed points did not.
  ParameterStore initial, final_store;
  std::mt19937_64 rng(0);
  AnchorModel::Initialize(&initial, d.seed_points, AnchorModelOptions::FromConfig(ShortRun(40)),
                          rng);
  ReadCheckpoint(Stage1CheckpointPath(run), &final_store);
  EXPECT_NE(AnchorModel::Count(final_store), AnchorModel::Count(initial));
  EXPECT_EQ(AnchorModel::Count(final_store), result.anchors);
}

TEST_F(Stage1Test, ResumingGivesTheUninterruptedResult) {
  const Dataset d = LoadDataset(root_ / "scene");
  const fs::path straight = root_ / "run_straight", split = root_ / "run_split";
  TrainStage1(d, ShortRun(24), straight, Quiet());
  Stage1Options first = Quiet();
  first.stop_after = 13;  // mid-way, between checkpoints, after some growing
  const Stage1Result stopped = TrainStage1(d, ShortRun(24), split, first);
  EXPECT_TRUE(stopped.stopped_early);
  EXPECT_FALSE(fs::exists(Stage1CheckpointPath(split)));
  Stage1Options second = Quiet();
  second.resume = LatestStage1Checkpoint(split);
  EXPECT_EQ(second.resume.filename(), "stage1_00000013.ckpt");
  TrainStage1(d, ShortRun(24), split, second);
  // The whole file: tensors, Adam moments and counters, RNG states, the config.
  testing::ExpectIdenticalCheckpointFiles(Stage1CheckpointPath(straight),
                                          Stage1CheckpointPath(split));
}

TEST_F(Stage1Test, KeepsOnlyTheNewestIntermediateCheckpoints) {
  const Dataset d = LoadDataset(root_ / "scene");
  const fs::path run = root_ / "run_keep";
  Config config = ShortRun(40);  // intermediate checkpoints at 10, 20 and 30
  config.Set("stage1.keep_checkpoints", "2", "test");
  TrainStage1(d, config, run, Quiet());
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(run / "checkpoints"))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"stage1.ckpt", "stage1_00000020.ckpt",
                                             "stage1_00000030.ckpt"}));
}

TEST_F(Stage1Test, SceneWithoutMasksTrainsRgbOnly) {
  const fs::path copy = root_ / "scene_rgb";
  fs::copy(root_ / "scene", copy, fs::copy_options::recursive);
  fs::remove_all(copy / "language_features");
  const Dataset d = LoadDataset(copy);
  ASSERT_FALSE(d.has_language());
  ::testing::internal::CaptureStderr();
  const Stage1Result r = TrainStage1(d, ShortRun(6), root_ / "run_rgb", Quiet());
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(r.losses, std::vector<std::string>{"photometric"});
  EXPECT_NE(log.find("skipping instance_contrastive"), std::string::npos) << log;
  EXPECT_NE(log.find("skipping hierarchical_contrastive"), std::string::npos) << log;
}

// A loss plugin from outside the project: the mean rendered colour should match the image's.
class MeanColourLoss : public ViewLossOf<MeanColourLoss> {
 public:
  const std::string& name() const override {
    static const std::string kName = "test_mean_colour";
    return kName;
  }
  template <typename S>
  double Compute(const ViewRender<S>& r, const ViewSupervision& s, double weight,
                 ViewRenderGradient<S>* g) const {
    const int n = r.pixels();
    double loss = 0;
    for (int c = 0; c < 3; ++c) {
      double diff = 0;
      for (int p = 0; p < n; ++p) diff += (double(r.rgb[c * n + p]) - (*s.rgb)[c * n + p]) / n;
      loss += diff * diff;
      if (g && g->rgb)
        for (int p = 0; p < n; ++p) g->rgb[c * n + p] += S(weight * 2 * diff / n);
    }
    return loss;
  }
};

TEST_F(Stage1Test, LossPluginFromOutsideTrainsByName) {
  if (!Losses().Contains("test_mean_colour"))
    RegisterLoss("test_mean_colour", "test plugin: squared error of the mean colour",
                 [](const LossContext&) { return std::make_unique<MeanColourLoss>(); });
  Config config = ShortRun(6);
  config.Set("stage1.losses", "[photometric, test_mean_colour]", "test");
  const Stage1Result r =
      TrainStage1(LoadDataset(root_ / "scene"), config, root_ / "run_plugin", Quiet());
  EXPECT_EQ(r.losses, (std::vector<std::string>{"photometric", "test_mean_colour"}));
  config.Set("stage1.losses", "[photometric, no_such_loss]", "test");
  testing::ExpectError([&] { MakeStage1Losses(config); }, "stage1.losses",
                       "unknown loss 'no_such_loss'", "test_mean_colour");
}

TEST(Checkpoint, RoundTripsAndRejectsDamage) {
  const fs::path dir = testing::MakeTempDir("ckpt");
  ParameterStore store;
  const int t = store.Add("a", 2, 3, {1, 2, 3, 4, 5, 6});
  store.Companion(t, "adam.m")[4] = 0.5;
  store.Add("empty", 0, 4);
  CheckpointInfo info;
  info.stage = 1;
  info.iteration = 77;
  info.metadata["config"] = "stage1:\n  iterations: 5\n";
  WriteCheckpoint(dir / "c.ckpt", info, store);
  ParameterStore back;
  const CheckpointInfo read = ReadCheckpoint(dir / "c.ckpt", &back);
  EXPECT_EQ(read.iteration, 77);
  EXPECT_EQ(read.metadata, info.metadata);
  EXPECT_EQ(back.Get("a").at(1, 2), 6);
  EXPECT_EQ(back.FindCompanion(back.Index("a"), "adam.m")[4], 0.5);
  EXPECT_EQ(back.Get("empty").rows, 0);

  std::string bytes = ReadFileBytes(dir / "c.ckpt");
  WriteFileAtomic(dir / "truncated.ckpt", bytes.substr(0, bytes.size() / 2));
  bytes[40] ^= 1;
  WriteFileAtomic(dir / "flipped.ckpt", bytes);
  WriteFileAtomic(dir / "other.ckpt", "not a checkpoint at all");
  for (const char* name : {"truncated.ckpt", "flipped.ckpt"}) {
    ParameterStore s;
    testing::ExpectError([&] { ReadCheckpoint(dir / name, &s); }, name, "checksum");
  }
  ParameterStore s;
  testing::ExpectError([&] { ReadCheckpoint(dir / "other.ckpt", &s); }, "other.ckpt", "bad magic");
  testing::ExpectError([&] { ReadCheckpoint(dir / "missing.ckpt", &s); }, "missing.ckpt");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sg
