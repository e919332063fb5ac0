#include "experiments/pipeline/stage3.h"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/json_file.h"
#include "core/io/lerf_labels.h"
#include "core/io/ply.h"
#include "core/model/gaussian_model.h"
#include "core/model/language_field.h"
#include "core/model/stage1_renderer.h"
#include "core/optim/training_loop.h"
#include "core/phase_profile.h"
#include "core/raster_camera.h"
#include "core/synthetic/scene_writer.h"
#include "experiments/pipeline/evaluate.h"
#include "experiments/pipeline/fit_gaussians.h"
#include "experiments/pipeline/query.h"
#include "experiments/pipeline/run_report.h"
#include "experiments/pipeline/selection_export.h"
#include "experiments/pipeline/stage1.h"
#include "losses/costs/language_cost.h"
#include "tests/checkpoint_files.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

Config ShortConfig() {
  Config c;
  c.Set("stage1.iterations", "30", "test");
  c.Set("stage2.clustering", "kmeans", "test");
  c.Set("stage2.num_superg", "30", "test");
  c.Set("stage3.iterations", "60", "test");
  return c;
}

// Stages 2 and 3 short, with the learned clustering.
Config ShortLearnedConfig() {
  Config c = ShortConfig();
  c.Set("stage2.clustering", "learned", "test");
  c.Set("stage2.iterations", "20", "test");
  c.Set("stage3.iterations", "20", "test");
  return c;
}

// A run folder holding `from`'s stage-1 checkpoint only.
fs::path CopyStage1(const fs::path& from, const fs::path& run) {
  fs::create_directories(run / "checkpoints");
  fs::copy_file(from / "checkpoints" / "stage1.ckpt", run / "checkpoints" / "stage1.ckpt");
  return run;
}

void TrainStages12(const Dataset& d, const Config& c, const fs::path& run) {
  Stage1Options quiet;
  quiet.show_progress = false;
  TrainStage1(d, c, run, quiet);
  TrainStage2(d, c, run);
}

class Stage3Test : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = testing::MakeTempDir("stage3");
    synthetic::SynthOptions synth;
    synth.preset = "tiny";
    synthetic::GenerateSyntheticScene(root_ / "scene", synth);
    TrainStages12(LoadDataset(root_ / "scene"), ShortConfig(), root_ / "run");
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static fs::path root_;
};
fs::path Stage3Test::root_;

// The frozen weights give the loss that re-rendering the 512 channels gives (paper section 3.4),
// and each pixel's weights sum to its rendered alpha.
TEST_F(Stage3Test, WeightsGiveTheLossOfTheRenderedLanguageMap) {
  const Dataset d = LoadDataset(root_ / "scene");
  SuperGRun run;
  LoadSuperGRun(root_ / "run", &run);
  const int v = d.train[0];
  const LanguageViewTargets t = BuildLanguageTargets(d, v, run.stage1, run.superg, ShortConfig());
  ASSERT_GT(t.weights.rows(), 50);
  const int S = run.superg.num_superg, D = static_cast<int>(t.targets.cols());
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 1);
  RowMatrix<double> F(S, D);
  for (int k = 0; k < F.size(); ++k) F.data()[k] = n(rng);
  F.rowwise().normalize();
  RowMatrix<float> of_anchor(run.superg.superg_of_anchor.size(), D);
  for (size_t a = 0; a < run.superg.superg_of_anchor.size(); ++a)
    of_anchor.row(a) = F.row(run.superg.superg_of_anchor[a]).cast<float>();
  const raster::RasterCamera camera = ToRasterCamera(d.views[v].camera, d.views[v].pose);
  std::vector<float> alpha;
  const std::vector<float> map =
      RenderAnchorValues(run.stage1, camera, of_anchor, nullptr, nullptr, &alpha);
  const size_t plane = static_cast<size_t>(camera.width) * camera.height;
  double rendered = 0;
  for (int r = 0; r < t.weights.rows(); ++r) {
    const int p = t.weights.pixels[r];
    Eigen::VectorXd l(D);
    for (int c = 0; c < D; ++c) l[c] = map[c * plane + p];
    rendered += 1 - l.dot(t.targets.row(t.target_of_row[r]).cast<double>().transpose()) / l.norm();
    double sum = 0;
    for (uint32_t k = t.weights.offsets[r]; k < t.weights.offsets[r + 1]; ++k)
      sum += t.weights.weight[k];
    ASSERT_NEAR(sum, alpha[p], 1e-5) << "pixel " << p;
  }
  rendered /= t.weights.rows();
  EXPECT_NEAR(LanguageCosineCost::Loss(t, F), rendered, 1e-4);
}

TEST_F(Stage3Test, TrainsWritesCheckpointThreeAndEvaluates) {
  const Dataset d = LoadDataset(root_ / "scene");
  Config c = ShortConfig();
  c.Set("stage3.iterations", "0", "test");
  const double untrained = TrainStage3(d, c, root_ / "run").loss;
  const Stage3Result r = TrainStage3(d, ShortConfig(), root_ / "run");
  EXPECT_EQ(r.method, "learned");
  EXPECT_EQ(r.views, static_cast<int>(d.train.size()));
  EXPECT_GT(r.supervised_pixels, 0);
  EXPECT_GE(r.entries_per_pixel, 1.0);
  EXPECT_LT(r.loss, 0.8 * untrained);
  for (const char* f : {"metrics.json", "summary.md", "config.yaml"})
    EXPECT_TRUE(fs::exists(root_ / "run" / "stage3" / f)) << f;

  LanguageScene scene;
  LoadLanguageScene(root_ / "run", &scene);
  EXPECT_EQ(scene.language.rows(), scene.run.superg.num_superg);
  EXPECT_NEAR(scene.language.row(0).norm(), 1.0f, 1e-5f);
  EXPECT_GT(scene.bytes(), 0u);

  // A text query selects a whole instance group; its visible pixels lie within the amodal mask.
  const TextFeatures& texts = *d.text_features;
  const Eigen::VectorXf query = texts.embeddings.row(texts.Require("table", "test")).transpose();
  const TextSelection s =
      SelectByRelevance(scene, Relevance(scene.language, query, RelevanceNegatives(texts, c), 10));
  EXPECT_GE(s.superg_count, 1);
  EXPECT_EQ(scene.run.superg.instance_of_superg[s.superg], s.instance);
  const View& view = d.views[d.test[0]];
  const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
  const cv::Mat amodal = SelectionMask(scene.run.stage1, s.keep_anchor, camera, 0.7);
  const cv::Mat visible = VisibleSelectionMask(scene.run.stage1, s.keep_anchor, camera, 0.7);
  EXPECT_GT(cv::countNonZero(amodal), 0);
  EXPECT_LE(cv::countNonZero(visible & ~amodal), cv::countNonZero(visible) / 20 + 2);

  for (const std::string protocol : {"lerf-ovs", "semantic"}) {
    const fs::path out = root_ / "run" / "eval" / protocol;
    const EvalResult e = Evaluate(d, scene, c, protocol, texts, out);
    EXPECT_GE(e.miou, 0.0);
    EXPECT_LE(e.miou, 1.0);
    EXPECT_GE(e.macc, 0.0);
    EXPECT_LE(e.macc, 1.0);
    EXPECT_GT(e.pairs, 0);
    EXPECT_FALSE(e.classes.empty());
    EXPECT_GT(e.seconds_per_query, 0.0);
    EXPECT_GT(e.peak_rss_mb, 0.0);
    const nlohmann::json j = ReadJsonFile(out / "metrics.json");
    EXPECT_EQ(j["protocol"], protocol);
    EXPECT_EQ(j["classes"].size(), e.classes.size());
    EXPECT_TRUE(fs::exists(out / "results.md"));
    EXPECT_FALSE(fs::is_empty(out / "overlays"));
    EXPECT_EQ(std::distance(fs::directory_iterator(out / "masks"), fs::directory_iterator()),
              std::distance(fs::directory_iterator(out / "overlays"), fs::directory_iterator()));
    if (protocol == "lerf-ovs")  // the scored masks: 0/255 at the view's size
      for (const auto& f : fs::directory_iterator(out / "masks")) {
        const cv::Mat m = ReadLabelImage(f.path());
        EXPECT_EQ(cv::countNonZero(m == 0) + cv::countNonZero(m == 255), m.rows * m.cols);
        EXPECT_EQ(m.cols, d.views[d.test[0]].camera.width);
      }
    if (protocol == "lerf-ovs") {
      ASSERT_EQ(e.amodal.size(), 1u);  // the synthetic scene has a partly hidden object
      EXPECT_GT(e.amodal[0].frames, 0);
    }
  }
  testing::ExpectError([&] { Evaluate(d, scene, c, "coco", texts, root_ / "x"); }, "--protocol",
                       "lerf-ovs, semantic, scannet, scannet-3d");
  // The ScanNet protocols need a ScanNet scene.
  testing::ExpectError([&] { Evaluate(d, scene, c, "scannet-3d", texts, root_ / "y"); },
                       "--protocol", "ScanNet scene");
  EXPECT_FALSE(fs::exists(root_ / "x"));

  // The run report shows every stage's pictures and the evaluations' tables, self-contained in
  // HTML.
  EXPECT_GE(WriteRunReport(root_ / "run"), 6);
  const std::string md = ReadFileBytes(root_ / "run" / "report.md"),
                    html = ReadFileBytes(root_ / "run" / "report.html");
  for (const char* part :
       {"3D selection (LERF-OVS)", "stage2/previews/", "eval/lerf-ovs/overlays/", "Per class"})
    EXPECT_NE(md.find(part), std::string::npos) << part;
  EXPECT_NE(html.find("<img src=\"data:image/png;base64,"), std::string::npos);
  EXPECT_EQ(html.find("src=\"stage"), std::string::npos);  // no image is referenced by path
  testing::ExpectError([&] { WriteRunReport(root_ / "nowhere"); }, "nowhere", "not a run folder");
}

// The training-free methods write the same checkpoint, and the learned field can start from the
// registration: fitted to it before any cosine step, it is already far below a random start.
TEST_F(Stage3Test, RegistrationAndTheLearnedFieldStartedFromIt) {
  const Dataset d = LoadDataset(root_ / "scene");
  Config c = ShortConfig();
  c.Set("stage3.method", "registration", "test");
  const Stage3Result reg = TrainStage3(d, c, root_ / "run");
  EXPECT_GT(reg.method_details.at("factor_nonzeros"), 0.0);
  EXPECT_EQ(ReadJsonFile(root_ / "run" / "stage3" / "metrics.json")["method_details"]["lambda"],
            0.001);
  LanguageScene scene;
  LoadLanguageScene(root_ / "run", &scene);
  EXPECT_NEAR(scene.language.row(0).norm(), 1.0f, 1e-5f);

  Config learned = ShortConfig();
  learned.Set("stage3.iterations", "0", "test");
  const double random_start = TrainStage3(d, learned, root_ / "run").loss;
  learned.Set("stage3.init", "registration", "test");
  const double registered_start = TrainStage3(d, learned, root_ / "run").loss;
  EXPECT_LT(registered_start, 0.5 * random_start);
  EXPECT_LT(registered_start, reg.loss + 0.1);
}

// Stages 2 and 3 interrupted mid-way and resumed from their latest intermediate checkpoints write
// the very checkpoints of uninterrupted runs, and the resumed runs take only the missing steps.
TEST_F(Stage3Test, ResumingStagesTwoAndThreeGivesTheUninterruptedResult) {
  const Dataset d = LoadDataset(root_ / "scene");
  Config c = ShortLearnedConfig();
  c.Set("stage2.checkpoint_every", "5", "test");
  c.Set("stage3.checkpoint_every", "5", "test");
  const fs::path straight = CopyStage1(root_ / "run", root_ / "resume_straight"),
                 split = CopyStage1(root_ / "run", root_ / "resume_split");
  auto steps_of = [](const std::function<void()>& train) {
    PhaseProfile phases;
    const ActivePhaseProfile profiling(&phases);
    train();
    return phases.Calls(kTrainingStepPhase);
  };
  for (int stage : {2, 3}) {
    SCOPED_TRACE("stage " + std::to_string(stage));
    auto train = [&](const fs::path& run, const StageRunOptions& o) {
      return stage == 2 ? TrainStage2(d, c, run, o).stopped_early
                        : TrainStage3(d, c, run, o).stopped_early;
    };
    EXPECT_FALSE(train(straight, {}));
    StageRunOptions first;
    first.stop_after = 13;
    EXPECT_TRUE(train(split, first));
    EXPECT_FALSE(fs::exists(CheckpointPath(split, stage)));
    StageRunOptions second;
    second.resume = LatestIntermediateCheckpoint(split, stage);
    EXPECT_EQ(second.resume.filename(), "stage" + std::to_string(stage) + "_00000013.ckpt");
    EXPECT_EQ(steps_of([&] { EXPECT_FALSE(train(split, second)); }), 7);
    testing::ExpectIdenticalCheckpointFiles(CheckpointPath(straight, stage),
                                            CheckpointPath(split, stage));
    // Only the newest two intermediate ones are kept (stageN.keep_checkpoints).
    EXPECT_FALSE(fs::exists(IntermediateCheckpointPath(straight, stage, 5)));
    EXPECT_TRUE(fs::exists(IntermediateCheckpointPath(straight, stage, 10)));
    EXPECT_TRUE(fs::exists(IntermediateCheckpointPath(straight, stage, 15)));
  }
  // A method without a training loop has nothing to resume.
  Config kmeans = c;
  kmeans.Set("stage2.clustering", "kmeans", "test");
  StageRunOptions resume;
  resume.resume = LatestIntermediateCheckpoint(split, 2);
  testing::ExpectError([&] { TrainStage2(d, kmeans, split, resume); }, "--resume",
                       "no training loop");
}

// stage3.association: with the learned clustering, soft renders each anchor over its candidate
// SuperGs (more SuperGs per pixel, rows still summing to alpha) and hard through the assignment;
// queries render through what checkpoint 3 records. K-means has no association: hard either way.
TEST_F(Stage3Test, SoftAndHardAssociation) {
  const Dataset d = LoadDataset(root_ / "scene");
  Config c = ShortLearnedConfig();
  const fs::path run = CopyStage1(root_ / "run", root_ / "association");
  TrainStage2(d, c, run);
  SuperGRun stored;
  LoadSuperGRun(run, &stored);
  ASSERT_TRUE(stored.superg.soft);
  EXPECT_EQ(stored.superg.association.k, 3);

  const int v = d.train[0];
  const raster::RasterCamera camera = ToRasterCamera(d.views[v].camera, d.views[v].pose);
  std::vector<float> alpha;
  const int anchors = static_cast<int>(stored.superg.superg_of_anchor.size());
  RenderAnchorValues(stored.stage1, camera, RowMatrix<float>::Zero(anchors, 1), nullptr, nullptr,
                     &alpha);
  double entries[2] = {0, 0};
  for (const std::string mode : {"hard", "soft"}) {
    SCOPED_TRACE(mode);
    SuperGSet g = stored.superg;
    ChooseAssociation(mode, &g);
    EXPECT_EQ(g.soft, mode == "soft");
    const LanguageViewTargets t = BuildLanguageTargets(d, v, stored.stage1, g, c);
    ASSERT_GT(t.weights.rows(), 50);
    entries[mode == "soft"] = double(t.weights.entries()) / t.weights.rows();
    for (int r = 0; r < t.weights.rows(); ++r) {
      double sum = 0;
      for (uint32_t k = t.weights.offsets[r]; k < t.weights.offsets[r + 1]; ++k)
        sum += t.weights.weight[k];
      ASSERT_NEAR(sum, alpha[t.weights.pixels[r]], 1e-5) << "pixel " << t.weights.pixels[r];
    }
    c.Set("stage3.association", mode, "test");
    EXPECT_EQ(TrainStage3(d, c, run).association, mode);
    EXPECT_EQ(ReadJsonFile(run / "stage3" / "metrics.json")["association"], mode);
    LanguageScene scene;
    LoadLanguageScene(run, &scene);
    EXPECT_EQ(scene.run.superg.soft, mode == "soft");
  }
  EXPECT_GT(entries[1], entries[0]);
  testing::ExpectError([&] { ChooseAssociation("fuzzy", &stored.superg); }, "stage3.association",
                       "soft or hard", "fuzzy");

  // K-means only assigns: soft falls back to hard, and the run says so.
  const fs::path kmeans_run = root_ / "run";
  Config kmeans = ShortConfig();
  kmeans.Set("stage3.association", "soft", "test");
  EXPECT_EQ(TrainStage3(d, kmeans, kmeans_run).association, "hard");
}

// The export: the object and the rest as 3DGS PLYs that the project's reader reads back and that
// render the selection's alpha at the view they were decoded at, and per view the masks that a
// query scores, as 0/255 PNGs.
TEST_F(Stage3Test, ExportsTheSelectionAsPlysAndMasks) {
  const Dataset d = LoadDataset(root_ / "scene");
  SuperGRun run;
  LoadSuperGRun(root_ / "run", &run);
  const std::vector<int> instance = run.superg.InstanceOfAnchor();
  std::vector<uint8_t> keep(instance.size());
  int kept = 0;
  for (size_t a = 0; a < keep.size(); ++a) kept += keep[a] = instance[a] == instance[0];
  ASSERT_GT(kept, 0);
  ASSERT_LT(kept, static_cast<int>(keep.size()));
  const fs::path dir = root_ / "export";
  const SelectionExport e = ExportSelection(d, run, keep, 0.7, dir);
  EXPECT_EQ(e.views, static_cast<int>(d.views.size()));
  const GaussianCloud object = ReadGaussianPly(dir / "object.ply");
  const GaussianCloud rest = ReadGaussianPly(dir / "scene_without_object.ply");
  EXPECT_EQ(static_cast<int>(object.size()), e.object_gaussians);
  EXPECT_EQ(static_cast<int>(rest.size()), e.rest_gaussians);
  const View& reference = d.views[d.train.front()];
  const raster::RasterCamera at = ToRasterCamera(reference.camera, reference.pose);
  EXPECT_EQ(object.size() + rest.size(), NeuralGaussianCloud(run.stage1, at, {}, {}, {}).size());
  ASSERT_EQ(object.extra_names, (std::vector<std::string>{"superg", "instance", "part"}));
  for (size_t q = 0; q < object.size(); ++q)
    EXPECT_EQ(object.extra[3 * q + 1], static_cast<float>(instance[0]));

  // Drawn white on black, the object's PLY gives the selection's alpha at the reference view.
  GaussianCloud white = object;
  std::fill(white.sh_dc.begin(), white.sh_dc.end(), RgbToShDc(1.0f));
  ParameterStore store;
  GaussianModel::FromCloud(&store, white);
  const float black[3] = {0, 0, 0};
  const cv::Mat drawn = RenderGaussianModel(store, 0, 0, reference.camera, reference.pose, black);
  std::vector<float> alpha;
  RenderAnchorValues(run.stage1, at, RowMatrix<float>::Ones(keep.size(), 1), nullptr, &keep,
                     &alpha);
  double worst = 0, covered = 0;
  for (int y = 0; y < drawn.rows; ++y)
    for (int x = 0; x < drawn.cols; ++x) {
      const float a = alpha[static_cast<size_t>(y) * drawn.cols + x];
      worst = std::max(worst, double(std::abs(drawn.at<cv::Vec3f>(y, x)[0] - a)));
      covered += a;
    }
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(covered, 10.0);

  for (const View& view : d.views) {
    const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    const cv::Mat amodal = ReadLabelImage(dir / "masks" / (view.FileStem() + "_amodal.png"));
    const cv::Mat visible = ReadLabelImage(dir / "masks" / (view.FileStem() + "_visible.png"));
    cv::Mat expected_amodal, expected_visible;
    SelectionMask(run.stage1, keep, camera, 0.7).convertTo(expected_amodal, CV_32S, 255);
    VisibleSelectionMask(run.stage1, keep, camera, 0.7).convertTo(expected_visible, CV_32S, 255);
    EXPECT_EQ(cv::countNonZero(amodal != expected_amodal), 0) << view.name;
    EXPECT_EQ(cv::countNonZero(visible != expected_visible), 0) << view.name;
  }
}

TEST(Relevance, PrefersTheQueryOverTheNegatives) {
  RowMatrix<float> language(3, 2);
  language << 1, 0, 0, 1, 0.8f, 0.6f;
  RowMatrix<float> negatives(1, 2);
  negatives << 0, 1;
  const Eigen::Vector2f query(1, 0);
  const std::vector<float> r = Relevance(language, query, negatives, 10);
  EXPECT_GT(r[0], r[2]);
  EXPECT_GT(r[2], r[1]);
  EXPECT_NEAR(r[0], 1 / (1 + std::exp(-10.0f)), 1e-6);
  const std::vector<float> cosine = Relevance(language, query, RowMatrix<float>(0, 2), 10);
  EXPECT_FLOAT_EQ(cosine[2], 0.8f);
  testing::ExpectError([&] { Relevance(language, Eigen::Vector3f(1, 0, 0), negatives, 10); },
                       "query", "dimensions");
}

TEST(MaskIoU, CountsOverlapOverUnion) {
  cv::Mat a = cv::Mat::zeros(4, 4, CV_8U), b = cv::Mat::zeros(4, 4, CV_8U);
  EXPECT_EQ(MaskIoU(a, b), 0.0);
  a(cv::Rect(0, 0, 2, 2)) = 1;
  b(cv::Rect(1, 0, 2, 2)) = 1;
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 2.0 / 6.0);
}

// The layout a user of the real LERF-OVS release has: lerf_ovs/<scene>/{images/*.jpg, sparse/0,
// language_features/}, labels in lerf_ovs/label/<scene>/frame_XXXXX.{json,jpg}, and the text
// features given separately. Made from the synthetic scene, then trained and evaluated.
TEST(LerfOvsLayout, TrainsAndEvaluatesFromTheReleaseLayout) {
  const fs::path root = testing::MakeTempDir("lerf_layout");
  synthetic::SynthOptions synth;
  synth.preset = "tiny";
  synth.seed = 3;
  synthetic::GenerateSyntheticScene(root / "synthetic", synth);
  const fs::path scene = root / "lerf_ovs" / "teatime",
                 labels = root / "lerf_ovs" / "label" / "teatime";
  fs::create_directories(scene / "images");
  fs::create_directories(labels);
  fs::copy(root / "synthetic" / "sparse", scene / "sparse", fs::copy_options::recursive);
  fs::copy(root / "synthetic" / "language_features", scene / "language_features",
           fs::copy_options::recursive);
  fs::copy(root / "synthetic" / "text_features.json", root / "text_features.json");
  for (const auto& e : fs::directory_iterator(root / "synthetic" / "images")) {
    const cv::Mat image = cv::imread(e.path().string());
    cv::imwrite((scene / "images" / (e.path().stem().string() + ".jpg")).string(), image,
                {cv::IMWRITE_JPEG_QUALITY, 95});
  }
  std::string images = ReadFileBytes(scene / "sparse" / "0" / "images.txt");
  for (size_t at; (at = images.find(".png")) != std::string::npos;) images.replace(at, 4, ".jpg");
  WriteFileAtomic(scene / "sparse" / "0" / "images.txt", images);
  int frames = 0, pairs = 0;
  for (const auto& e : fs::directory_iterator(root / "synthetic" / "label")) {
    LerfFrameLabel label = ReadLerfLabel(e.path());
    const std::string stem = e.path().stem().string();
    label.image_name = stem + ".jpg";
    WriteLerfLabel(labels / (stem + ".json"), label);
    fs::copy(scene / "images" / (stem + ".jpg"), labels / (stem + ".jpg"));
    ++frames;
    pairs += static_cast<int>(label.Categories().size());
  }
  ASSERT_GT(frames, 0);

  Config c = ShortConfig();
  c.Set("scene.labels", "../label/teatime", "test");
  c.Set("scene.text_features", "../../text_features.json", "test");
  const Dataset d = LoadDataset(scene, DatasetOptions::FromConfig(c));
  EXPECT_EQ(d.format, "colmap");
  EXPECT_EQ(static_cast<int>(d.test.size()), frames);  // the labelled frames are held out
  EXPECT_EQ(static_cast<int>(d.labels.size()), frames);
  ASSERT_TRUE(d.has_language());
  ASSERT_TRUE(d.text_features.has_value());
  const fs::path run = root / "run";
  TrainStages12(d, c, run);
  TrainStage3(d, c, run);
  LanguageScene s;
  LoadLanguageScene(run, &s);
  const EvalResult e = Evaluate(d, s, c, "lerf-ovs", *d.text_features, run / "eval");
  EXPECT_EQ(e.pairs, pairs);
  EXPECT_GE(e.miou, 0.0);
  EXPECT_TRUE(e.amodal.empty());  // no synthetic ground truth here
  fs::remove_all(root);
}

TEST(Stage3, NeedsTheStageTwoCheckpoint) {
  const fs::path empty = testing::MakeTempDir("stage3_empty");
  Dataset d;
  testing::ExpectError([&] { TrainStage3(d, Config(), empty); }, "stage1.ckpt", "missing");
  LanguageScene s;
  testing::ExpectError([&] { LoadLanguageScene(empty, &s); }, "missing");
  fs::remove_all(empty);
}

}  // namespace
}  // namespace sg
