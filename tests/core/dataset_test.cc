#include "core/dataset.h"

#include <gtest/gtest.h>

#include <set>

#include "core/config/config.h"
#include "core/error.h"
#include "core/io/colmap.h"
#include "core/io/file.h"
#include "core/synthetic/scene_writer.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::ExpectError;

class DatasetOnTinyScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(testing::MakeTempDir("dataset"));
    synthetic::SynthOptions options;
    options.preset = "tiny";
    options.seed = 2;
    synthetic::GenerateSyntheticScene(*root_ / "scene", options);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  fs::path Copy(const std::string& name) {
    const fs::path dst = *root_ / name;
    fs::remove_all(dst);
    fs::copy(*root_ / "scene", dst, fs::copy_options::recursive);
    return dst;
  }
  static fs::path* root_;
};
fs::path* DatasetOnTinyScene::root_ = nullptr;

TEST_F(DatasetOnTinyScene, BinaryModelLoadsLikeTheTextModel) {
  const fs::path scene = Copy("binary");
  const fs::path sparse = scene / "sparse" / "0";
  WriteColmapBinary(ReadColmapText(sparse), sparse);
  for (const char* f : {"cameras.txt", "images.txt", "points3D.txt"}) fs::remove(sparse / f);
  const Dataset text = LoadDataset(*root_ / "scene"), binary = LoadDataset(scene);
  ASSERT_EQ(text.views.size(), binary.views.size());
  for (size_t v = 0; v < text.views.size(); ++v) {
    EXPECT_EQ(text.views[v].name, binary.views[v].name);
    EXPECT_TRUE(text.views[v].pose.R.isApprox(binary.views[v].pose.R, 1e-12));
    EXPECT_EQ(cv::norm(text.views[v].rgb, binary.views[v].rgb, cv::NORM_INF), 0.0);
  }
  EXPECT_EQ(text.seed_points.size(), binary.seed_points.size());
  EXPECT_EQ(text.train, binary.train);
}

TEST_F(DatasetOnTinyScene, DownscaleShrinksImagesCamerasAndMasks) {
  DatasetOptions options;
  options.image_downscale = 2;
  const Dataset d = LoadDataset(*root_ / "scene", options);
  EXPECT_EQ(d.views[0].camera.width, 32);
  EXPECT_EQ(d.views[0].rgb.cols, 32);
  EXPECT_EQ(d.views[0].rgb.rows, 24);
  const LanguageMasks m = d.LanguageFor(d.train[0]);
  EXPECT_EQ(m.width(), 32);
  EXPECT_EQ(m.height(), 24);
  // The semantic labels too, nearest: every class in the small map is one of the full map's.
  const cv::Mat small = d.SemanticFor(d.test[0]);
  EXPECT_EQ(small.cols, 32);
  EXPECT_EQ(small.rows, 24);
  const cv::Mat full = LoadDataset(*root_ / "scene").SemanticFor(d.test[0]);
  std::set<int> full_classes(full.begin<int>(), full.end<int>());
  for (auto it = small.begin<int>(); it != small.end<int>(); ++it)
    EXPECT_TRUE(full_classes.count(*it)) << *it;
}

TEST_F(DatasetOnTinyScene, OptionsComeFromConfig) {
  Config config;
  config.Set("scene.image_downscale", "2", "test");
  config.Set("scene.background", "[0, 0, 0]", "test");
  const DatasetOptions o = DatasetOptions::FromConfig(config);
  EXPECT_EQ(o.image_downscale, 2);
  EXPECT_EQ(o.background, Eigen::Vector3f::Zero());
  EXPECT_EQ(o.images, fs::path("images"));
}

TEST_F(DatasetOnTinyScene, SplitFallbacks) {
  const fs::path scene = Copy("splits");
  fs::remove(scene / "split.json");
  // With labels: every image trains and the labelled frames are evaluated (LangSplat), or, with
  // scene.hold_out_labelled, the labelled frames are held out.
  const Dataset by_labels = LoadDataset(scene);
  ASSERT_FALSE(by_labels.labels.empty());
  EXPECT_EQ(by_labels.test.size(), by_labels.labels.size());
  EXPECT_EQ(by_labels.train.size(), by_labels.views.size());
  for (int v : by_labels.test) EXPECT_TRUE(by_labels.labels.count(by_labels.views[v].name));
  EXPECT_NE(by_labels.split.find("every image trains"), std::string::npos) << by_labels.split;
  Config hold;
  hold.Set("scene.hold_out_labelled", "true", "test");
  const Dataset held = LoadDataset(scene, DatasetOptions::FromConfig(hold));
  EXPECT_EQ(held.test, by_labels.test);
  EXPECT_EQ(held.train.size() + held.test.size(), held.views.size());
  for (int v : held.train) EXPECT_FALSE(held.labels.count(held.views[v].name));
  EXPECT_NE(held.split.find("held out"), std::string::npos) << held.split;
  EXPECT_NE(DescribeDataset(held).find("split: " + held.split), std::string::npos);
  fs::remove_all(scene / "label");
  DatasetOptions options;
  options.test_every = 4;
  const Dataset every = LoadDataset(scene, options);
  EXPECT_EQ(every.test.size(), 3u);  // views 0, 4, 8 of 10
  EXPECT_EQ(LoadDataset(scene).test.size(), 0u);
}

TEST_F(DatasetOnTinyScene, BadScenesNameTheProblem) {
  {
    const fs::path scene = Copy("bad_split");
    WriteFileAtomic(scene / "split.json",
                    R"({"train": ["frame_00001", "frame_99999"], "test": []})");
    ExpectError([&] { LoadDataset(scene); }, "frame_99999");
  }
  {
    const fs::path scene = Copy("bad_label");
    fs::copy_file(scene / "label" / "frame_00003.json", scene / "label" / "frame_00077.json");
    ExpectError([&] { LoadDataset(scene); }, "frame_00077.json");
  }
  {
    const fs::path scene = Copy("no_images");
    fs::remove_all(scene / "images");
    ExpectError([&] { LoadDataset(scene); }, "images");
  }
  {
    const fs::path scene = Copy("wrong_size");
    const fs::path image = scene / "images" / "frame_00001.png";
    fs::copy_file(testing::FixtureDir() / "rgba_3x2.png", image,
                  fs::copy_options::overwrite_existing);
    ExpectError([&] { LoadDataset(scene); }, "frame_00001.png");
  }
  DatasetOptions blender;
  blender.format = "blender";
  ExpectError([&] { LoadDataset(*root_ / "scene", blender); }, "transforms_train.json");
  DatasetOptions labels;
  labels.labels = *root_ / "nowhere";
  ExpectError([&] { LoadDataset(*root_ / "scene", labels); }, "nowhere");
  ExpectError([&] { LoadDataset(*root_ / "missing"); }, "not found");
}

TEST(DatasetOnLego, LoadsTheBlenderScene) {
  SG_REQUIRE_SHARED_DATA(data);
  const Dataset d = LoadDataset(data / "lego");
  EXPECT_EQ(d.format, "blender");
  EXPECT_EQ(d.train.size(), 100u);
  EXPECT_EQ(d.test.size(), 200u);
  EXPECT_EQ(d.views[0].rgb.cols, 400);
  EXPECT_EQ(d.views[0].rgb.rows, 400);
  EXPECT_FALSE(d.views[0].alpha.empty());
  EXPECT_NEAR(d.views[0].camera.fx, 0.5 * 400 / std::tan(0.5 * 0.6911112070083618), 1e-6);
  EXPECT_FALSE(d.has_language());
  // Composited on white: a corner pixel (background) is white.
  EXPECT_NEAR(d.views[0].rgb.at<cv::Vec3f>(0, 0)[0], 1.0f, 1e-6);
  DatasetOptions black;
  black.background = Eigen::Vector3f::Zero();
  black.image_downscale = 2;
  const Dataset small = LoadDataset(data / "lego", black);
  EXPECT_EQ(small.views[0].rgb.cols, 200);
  EXPECT_NEAR(small.views[0].camera.fx, d.views[0].camera.fx / 2, 1e-9);
  EXPECT_NEAR(small.views[0].rgb.at<cv::Vec3f>(0, 0)[0], 0.0f, 1e-6);
}

}  // namespace
}  // namespace sg
