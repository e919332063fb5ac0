#include "experiments/pipeline/stage2.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/io/file.h"
#include "core/io/ply.h"
#include "core/model/anchor_model.h"
#include "core/synthetic/scene_writer.h"
#include "experiments/pipeline/click.h"
#include "experiments/pipeline/stage1.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

// What each stage2.features choice hands the clustering: positions and f^g always, then nothing,
// the lifted instance features, the hierarchical ones, both side by side, or f^s.
TEST(ClusteringInputs, FollowTheFeaturesChoice) {
  ParameterStore stage1;
  stage1.Add(AnchorModel::kPosition, 2, 3, {0, 1, 2, 3, 4, 5});
  stage1.Add(AnchorModel::kFeature, 2, 1, {7, 8});
  stage1.Add(AnchorModel::kSegmentation, 2, 4, {1, 2, 3, 4, 5, 6, 7, 8});
  AnchorSegmentation lifted;
  lifted.instance = RowMatrix<float>::Constant(2, 2, 0.5f);
  lifted.hierarchical = RowMatrix<float>::Constant(2, 3, -1.0f);
  EXPECT_EQ(ClusteringInputs(stage1, "xyz_geometry", lifted).segmentation.cols(), 0);
  EXPECT_EQ(ClusteringInputs(stage1, "plus_instance", lifted).segmentation, lifted.instance);
  EXPECT_EQ(ClusteringInputs(stage1, "plus_hierarchical", lifted).segmentation,
            lifted.hierarchical);
  const AnchorFeatures both = ClusteringInputs(stage1, "instance_hierarchical", lifted);
  ASSERT_EQ(both.segmentation.cols(), 5);
  EXPECT_EQ(both.segmentation.leftCols(2), lifted.instance);
  EXPECT_EQ(both.segmentation.rightCols(3), lifted.hierarchical);
  const AnchorFeatures all = ClusteringInputs(stage1, "all", lifted);
  EXPECT_EQ(all.segmentation(1, 3), 8.0f);
  EXPECT_EQ(all.positions(1, 2), 5.0f);
  EXPECT_EQ(all.geometry(1, 0), 8.0f);
  testing::ExpectError([&] { ClusteringInputs(stage1, "both", lifted); }, "stage2.features",
                       "'both'");
}

TEST(SuperGGrouping, InstancesAreFeatureComponentsAndPartsStayInside) {
  // Six SuperGs on a line: 0-2 one object (parts {0, 1} and {2}), 3-5 another (one part).
  RowMatrix<float> positions(6, 3), instance(6, 2), hierarchical(6, 2);
  for (int i = 0; i < 6; ++i) {
    positions.row(i) << float(i), 0, 0;
    instance.row(i) << (i < 3 ? 1.0f : 0.0f), (i < 3 ? 0.0f : 1.0f);
    hierarchical.row(i) << (i < 2 || i > 2 ? 1.0f : 0.0f), (i == 2 ? 1.0f : 0.0f);
  }
  std::vector<int> of_anchor = {0, 1, 2, 3, 4, 5};
  SuperGSet s = MakeSuperGSet(of_anchor, 6, positions, {instance, hierarchical});
  GroupingOptions o;
  o.graph_k = 2;
  GroupSuperGs(&s, o);
  EXPECT_EQ(s.num_instances, 2);
  EXPECT_EQ(s.instance_of_superg, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(s.num_parts, 3);
  EXPECT_EQ(s.part_of_superg[0], s.part_of_superg[1]);
  EXPECT_NE(s.part_of_superg[1], s.part_of_superg[2]);
  EXPECT_EQ(s.part_of_superg[3], s.part_of_superg[5]);
  EXPECT_NE(s.part_of_superg[3],
            s.part_of_superg[0]);  // the same hierarchical feature, another object
}

// A SuperG that straddles two objects (its feature close to both) joins them under single
// linkage; under mean linkage it joins one, and the objects stay apart.
TEST(SuperGGrouping, MeanLinkageDoesNotChainThroughAStraddlingSuperG) {
  const int n = 7;
  RowMatrix<float> positions(n, 3), instance(n, 2), hierarchical = RowMatrix<float>::Ones(n, 2);
  for (int i = 0; i < n; ++i) {
    positions.row(i) << float(i), 0, 0;
    const float angle = i < 3 ? 0.0f : i == 3 ? 0.55f : 1.1f;  // cos(0.55) = 0.85, cos(1.1) = 0.45
    instance.row(i) << std::cos(angle), std::sin(angle);
  }
  std::vector<int> of_anchor = {0, 1, 2, 3, 4, 5, 6};
  SuperGSet s = MakeSuperGSet(of_anchor, n, positions, {instance, hierarchical});
  GroupingOptions o;
  o.graph_k = 2;
  GroupSuperGs(&s, o);
  EXPECT_EQ(s.num_instances, 1);
  o.linkage = "mean";
  GroupSuperGs(&s, o);
  EXPECT_EQ(s.num_instances, 2);
  EXPECT_EQ(s.instance_of_superg[0], s.instance_of_superg[2]);
  EXPECT_EQ(s.instance_of_superg[4], s.instance_of_superg[6]);
  EXPECT_NE(s.instance_of_superg[0], s.instance_of_superg[6]);
  o.linkage = "complete";
  EXPECT_THROW(GroupSuperGs(&s, o), Error);
}

class Stage2Test : public ::testing::TestWithParam<const char*> {
 protected:
  static void SetUpTestSuite() {
    root_ = testing::MakeTempDir("stage2");
    synthetic::SynthOptions synth;
    synth.preset = "tiny";
    synthetic::GenerateSyntheticScene(root_ / "scene", synth);
    Config c;
    c.Set("stage1.iterations", "30", "test");
    Stage1Options quiet;
    quiet.show_progress = false;
    TrainStage1(LoadDataset(root_ / "scene"), c, root_ / "run", quiet);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static fs::path root_;
};
fs::path Stage2Test::root_;

TEST_P(Stage2Test, ClustersGroupsAndWritesCheckpointTwo) {
  Config c;
  c.Set("stage2.clustering", GetParam(), "test");
  c.Set("stage2.num_superg", "40", "test");
  c.Set("stage2.iterations", "10", "test");
  const Dataset d = LoadDataset(root_ / "scene");
  const Stage2Result r = TrainStage2(d, c, root_ / "run");
  EXPECT_EQ(r.clustering, GetParam());
  EXPECT_GT(r.superg, 1);
  EXPECT_GE(r.instances, 1);
  EXPECT_GE(r.parts, r.instances);
  EXPECT_GT(r.labelled_anchors, 0);
  EXPECT_GE(r.purity, 0.0);
  EXPECT_LE(r.purity, 1.0);
  SuperGRun loaded;
  LoadSuperGRun(root_ / "run", &loaded);
  EXPECT_EQ(loaded.superg.num_superg, r.superg);
  EXPECT_EQ(loaded.superg.num_instances, r.instances);
  EXPECT_EQ(static_cast<int>(loaded.superg.superg_of_anchor.size()), r.anchors);
  // Checkpoint 2 holds what grouping needs: regrouping at the stage's thresholds gives its groups
  // again, and a lower tau_Hier (more edges between SuperGs, single linkage) fewer parts.
  SuperGSet regrouped = loaded.superg;
  GroupingOptions grouping = GroupingOptions::FromConfig(c);
  GroupSuperGs(&regrouped, grouping);
  EXPECT_EQ(regrouped.instance_of_superg, loaded.superg.instance_of_superg);
  EXPECT_EQ(regrouped.part_of_superg, loaded.superg.part_of_superg);
  grouping.tau_hier = -1;
  GroupSuperGs(&regrouped, grouping);
  EXPECT_EQ(regrouped.instance_of_superg, loaded.superg.instance_of_superg);
  EXPECT_LE(regrouped.num_parts, loaded.superg.num_parts);
  EXPECT_GE(regrouped.num_parts, regrouped.num_instances);
  const fs::path out = root_ / "run" / "stage2";
  for (const char* f :
       {"metrics.json", "summary.md", "config.yaml", "superg.ply", "instances.ply", "parts.ply"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const GaussianCloud cloud = ReadGaussianPly(out / "superg.ply");
  EXPECT_EQ(cloud.extra_names, (std::vector<std::string>{"superg", "instance", "part"}));
  EXPECT_GT(cloud.size(), 0u);
  const nlohmann::json m = nlohmann::json::parse(ReadFileBytes(out / "metrics.json"));
  EXPECT_EQ(m["superg"].get<int>(), r.superg);
  EXPECT_GT(m["peak_rss_mb"].get<double>(), 0.0);
  // The learned clustering's steps are profiled; the others have no steps.
  const bool learned = GetParam() == std::string("learned");
  EXPECT_EQ(m["phase_ms_per_step"]["steps"].get<int64_t>() > 0, learned);
  if (learned) {
    EXPECT_TRUE(m["phase_ms_per_step"].contains("network backward"));
  }
}

class Stage2ClickTest : public Stage2Test {};

TEST_P(Stage2ClickTest, ClicksSelectAcrossLevelsAndViews) {
  Config c;
  c.Set("stage2.clustering", GetParam(), "test");
  c.Set("stage2.num_superg", "40", "test");
  const Dataset d = LoadDataset(root_ / "scene");
  TrainStage2(d, c, root_ / "run");
  SuperGRun run;
  LoadSuperGRun(root_ / "run", &run);
  const int v = d.test[0];
  const int x = d.views[v].camera.width / 2, y = d.views[v].camera.height / 2;
  const ClickResult part = Click(d, run, c, v, x, y, "part", root_ / "click_part");
  const ClickResult object = Click(d, run, c, v, x, y, "instance", root_ / "click_instance");
  // The same SuperG; the part's parent is the instance, and the instance's parts include the part.
  EXPECT_EQ(part.superg, object.superg);
  EXPECT_EQ(part.instance, object.instance);
  EXPECT_EQ(run.superg.instance_of_superg[part.superg], object.instance);
  EXPECT_NE(std::find(object.parts.begin(), object.parts.end(), part.part), object.parts.end());
  EXPECT_EQ(part.parts, std::vector<int>{part.part});
  // Rendered at every test view, with a mask where the object is seen, scored against the truth.
  ASSERT_EQ(object.views.size(), d.test.size());
  EXPECT_GT(object.views[0].pixels, 0);
  EXPECT_GE(object.truth, 0);
  EXPECT_GE(object.mean_iou, 0.0);
  EXPECT_GE(object.views[0].pixels, part.views[0].pixels);
  for (int t : d.test)
    EXPECT_TRUE(fs::exists(root_ / "click_instance" / (d.views[t].name + ".png")));
  EXPECT_TRUE(fs::exists(root_ / "click_part" / "click.json"));
  testing::ExpectError([&] { Click(d, run, c, v, -1, 0, "part", root_ / "x"); }, "--pixel",
                       "outside");
  testing::ExpectError([&] { Click(d, run, c, 999, 0, 0, "part", root_ / "x"); }, "--view");
  testing::ExpectError([&] { Click(d, run, c, v, 0, 0, "object", root_ / "x"); }, "--level",
                       "instance or part");
}

INSTANTIATE_TEST_SUITE_P(Methods, Stage2Test,
                         ::testing::Values("learned", "kmeans", "vccs", "per_anchor"));
INSTANTIATE_TEST_SUITE_P(OneMethod, Stage2ClickTest, ::testing::Values("kmeans"));

TEST(Stage2, NeedsTheStageOneCheckpoint) {
  const fs::path empty = testing::MakeTempDir("stage2_empty");
  Dataset d;
  testing::ExpectError([&] { TrainStage2(d, Config(), empty); }, "stage1.ckpt", "train --stage 1");
  testing::ExpectError(
      [&] {
        SuperGRun run;
        LoadSuperGRun(empty, &run);
      },
      "stage1.ckpt", "missing");
  fs::remove_all(empty);
}

}  // namespace
}  // namespace sg
