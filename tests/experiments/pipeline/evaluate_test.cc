// The evaluation's numbers on inputs small enough to compute by hand: MaskIoU, and how Evaluate
// turns per-pair IoUs (lerf-ovs) and per-pixel labels (semantic) into its means, on a hand-built
// scene whose renders are known exactly.
#include "experiments/pipeline/evaluate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/io/json_file.h"
#include "core/io/semantic_labels.h"
#include "core/model/anchor_model.h"
#include "core/raster_camera.h"
#include "experiments/pipeline/query.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::ExpectError;

cv::Mat Mask(int rows, int cols, const cv::Rect& in, uint8_t value = 1) {
  cv::Mat m = cv::Mat::zeros(rows, cols, CV_8U);
  m(in).setTo(value);
  return m;
}

TEST(MaskIoU, HandComputedValues) {
  // Left two columns (8 pixels) against the top two rows (8): 4 shared of 12 covered.
  const cv::Mat left = Mask(4, 4, {0, 0, 2, 4}), top = Mask(4, 4, {0, 0, 4, 2});
  EXPECT_DOUBLE_EQ(MaskIoU(left, top), 4.0 / 12.0);
  EXPECT_DOUBLE_EQ(MaskIoU(left, left), 1.0);
  // A 1-pixel mask inside a 6-pixel one: 1 / 6.
  EXPECT_DOUBLE_EQ(MaskIoU(Mask(4, 4, {1, 1, 1, 1}), Mask(4, 4, {0, 0, 3, 2})), 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(MaskIoU(Mask(4, 4, {0, 0, 1, 1}), Mask(4, 4, {3, 3, 1, 1})), 0.0);
  EXPECT_DOUBLE_EQ(MaskIoU(cv::Mat::zeros(4, 4, CV_8U), cv::Mat::zeros(4, 4, CV_8U)), 0.0);
  // 0/255 masks (cv::Mat comparisons) against 0/1 ones (the renders): both mean "in".
  EXPECT_DOUBLE_EQ(MaskIoU(left, Mask(4, 4, {0, 0, 4, 2}, 255)), 4.0 / 12.0);
  ExpectError([&] { MaskIoU(left, cv::Mat::zeros(3, 4, CV_8U)); }, "MaskIoU", "different sizes");
}

TEST(MaskIoU, AnyNonZeroValueIsIn) {
  // The header: non-zero = in. Values 1 and 2 on the same pixels are the same mask.
  const cv::Mat ones = Mask(4, 4, {0, 0, 2, 4}, 1), twos = Mask(4, 4, {0, 0, 2, 4}, 2);
  EXPECT_DOUBLE_EQ(MaskIoU(ones, twos), 1.0);
}

// A scene whose renders are known: 4 x 4 views from the origin looking down +z; anchor "front"
// at z = 2 has one neural Gaussian so large and opaque that it covers every pixel with alpha
// 0.99, anchor "behind" sits behind the camera and is never drawn. SuperG 0 = {front} with
// language feature (1, 0), SuperG 1 = {behind} with (0, 1), each its own instance. Texts:
// apple (1, 0), banana (0, 1), cherry (-1, 0). So the query "apple" selects the whole image and
// "banana" nothing, and every pixel's semantic class is apple.
class EvaluateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing::MakeTempDir("evaluate");
    BuildScene();
    BuildDataset();
    texts_.names = {"apple", "banana", "cherry", "durian"};
    texts_.embeddings.resize(4, 2);
    texts_.embeddings << 1, 0,  //
        0, 1,                   //
        -1, 0,                  //
        0, -1;
  }
  void TearDown() override { fs::remove_all(root_); }

  void BuildScene() {
    AnchorModelOptions o;
    o.num_offsets = 1;
    o.feature_dim = o.segmentation_dim = o.instance_dim = o.hierarchical_dim = 1;
    o.hidden = 2;
    o.voxel_size = 0.1;
    ParameterStore& s = scene_.run.stage1;
    std::mt19937_64 rng(0);
    AnchorModel::Initialize(&s, {{0, 0, 2}, {0, 0, -5}}, o, rng);
    ASSERT_EQ(AnchorModel::Count(s), 2);
    const TensorView x = s.Get(AnchorModel::kPosition), scaling = s.Get(AnchorModel::kScaling);
    front_ = x.at(0, 2) > 0 ? 0 : 1;
    for (int i = 0; i < 2; ++i)
      for (int d = 0; d < 6; ++d) scaling.at(i, d) = std::log(20.0);
    // Every decoder output constant: opacity tanh(10), scale exp(s) sigmoid(10), rotation
    // identity.
    for (const char* name : {"mlp_opacity.w2", "mlp_cov.w2", "mlp_color.w2"}) {
      const TensorView w = s.Get(name);
      std::fill_n(w.data, w.size(), 0.0);
    }
    s.Get("mlp_opacity.b2").data[0] = 10;
    const double cov[7] = {10, 10, 10, 1, 0, 0, 0};
    std::copy(cov, cov + 7, s.Get("mlp_cov.b2").data);

    RowMatrix<float> positions(2, 3);
    for (int i = 0; i < 2; ++i)
      for (int a = 0; a < 3; ++a) positions(i, a) = static_cast<float>(x.at(i, a));
    AnchorSegmentation f;
    f.instance = f.hierarchical = RowMatrix<float>::Ones(2, 1);
    std::vector<int> of_anchor(2);
    of_anchor[front_] = 0;
    of_anchor[1 - front_] = 1;
    scene_.run.superg = MakeSuperGSet(of_anchor, 2, positions, f);
    scene_.run.superg.instance_of_superg = {0, 1};
    scene_.run.superg.part_of_superg = {0, 1};
    scene_.run.superg.num_instances = scene_.run.superg.num_parts = 2;
    scene_.language.resize(2, 2);
    scene_.language << 1, 0,  //
        0, 1;
    scene_.support = {1, 1};
  }

  static LerfObject Rectangle(const std::string& category, int x0, int y0, int x1, int y1) {
    // fillPoly includes the boundary: vertices on pixels x0..x1, y0..y1.
    return {category,
            {{double(x0), double(y0)},
             {double(x1), double(y0)},
             {double(x1), double(y1)},
             {double(x0), double(y1)}}};
  }

  void BuildDataset() {
    d_.root = root_ / "scene";
    fs::create_directories(d_.root);
    for (const char* name : {"v0", "v1"}) {
      View v;
      v.name = name;
      v.camera.width = v.camera.height = 4;
      v.camera.fx = v.camera.fy = 4;
      v.camera.cx = v.camera.cy = 2;
      v.rgb = cv::Mat::zeros(4, 4, CV_32FC3);
      d_.views.push_back(v);
    }
    d_.test = {0, 1};
    // v0: apple on the left two columns (8 pixels), banana the top right 2 x 2 (4 pixels);
    // v1: apple everywhere (16 pixels).
    LerfFrameLabel v0{
        "v0.jpg", 4, 4, {Rectangle("apple", 0, 0, 1, 3), Rectangle("banana", 2, 0, 3, 1)}};
    LerfFrameLabel v1{"v1.jpg", 4, 4, {Rectangle("apple", 0, 0, 3, 3)}};
    d_.labels["v0"] = v0;
    d_.labels["v1"] = v1;
    ASSERT_EQ(cv::countNonZero(v0.CategoryMasks().at("apple")), 8);
    ASSERT_EQ(cv::countNonZero(v0.CategoryMasks().at("banana")), 4);
    ASSERT_EQ(cv::countNonZero(v1.CategoryMasks().at("apple")), 16);

    // Semantic labels (apple 0, banana 1, cherry 2, durian 3, ignore 255).
    // v0: apple on the left two columns (8), banana top right (4), bottom right ignored (4);
    // v1: apple on the top row (4), cherry below (12). Durian is never present.
    ClassMap map;
    map.classes = {"apple", "banana", "cherry", "durian"};
    d_.class_map = map;
    d_.semantic_dir = d_.root / "semantic";
    fs::create_directories(d_.semantic_dir);
    cv::Mat s0(4, 4, CV_32S, cv::Scalar(0)), s1(4, 4, CV_32S, cv::Scalar(2));
    s0(cv::Rect(2, 0, 2, 2)).setTo(1);
    s0(cv::Rect(2, 2, 2, 2)).setTo(255);
    s1(cv::Rect(0, 0, 4, 1)).setTo(0);
    WriteSemanticLabels(d_.semantic_dir / "v0.png", s0, map);
    WriteSemanticLabels(d_.semantic_dir / "v1.png", s1, map);
  }

  const ClassScore& Class(const EvalResult& r, const std::string& name) {
    for (const ClassScore& c : r.classes)
      if (c.name == name) return c;
    ADD_FAILURE() << "no class " << name;
    static const ClassScore none;
    return none;
  }

  fs::path root_;
  LanguageScene scene_;
  Dataset d_;
  TextFeatures texts_;
  int front_ = 0;
};

TEST_F(EvaluateTest, TheHandBuiltSceneRendersAsDescribed) {
  const raster::RasterCamera camera = ToRasterCamera(d_.views[0].camera, d_.views[0].pose);
  std::vector<uint8_t> keep(2, 0);
  keep[front_] = 1;
  EXPECT_EQ(cv::countNonZero(SelectionMask(scene_.run.stage1, keep, camera, 0.7)), 16);
  keep = {1, 1};
  keep[front_] = 0;
  EXPECT_EQ(cv::countNonZero(SelectionMask(scene_.run.stage1, keep, camera, 0.7)), 0);
  RowMatrix<float> classes(3, 2);
  classes << 1, 0, 0, 1, -1, 0;
  const cv::Mat labels = SemanticMap(scene_, camera, classes);
  EXPECT_EQ(cv::countNonZero(labels == 0), 16);
}

TEST_F(EvaluateTest, LerfOvsAveragesThePairsAndEachQueryOverItsFrames) {
  // Pairs: (v0, apple) selection 16 pixels vs 8: IoU 0.5; (v0, banana) nothing selected vs 4:
  // IoU 0; (v1, apple) 16 vs 16: IoU 1.
  // mIoU = (0.5 + 0 + 1) / 3 = 0.5; mAcc@0.25 = 2 / 3; apple: IoU (0.5 + 1) / 2 = 0.75, both
  // frames pass; banana: IoU 0 in its one frame.
  Config c;
  const EvalResult r = Evaluate(d_, scene_, c, "lerf-ovs", texts_, root_ / "eval" / "lerf-ovs");
  EXPECT_EQ(r.pairs, 3);
  EXPECT_DOUBLE_EQ(r.miou, 0.5);
  EXPECT_DOUBLE_EQ(r.macc, 2.0 / 3.0);
  ASSERT_EQ(r.classes.size(), 2u);
  EXPECT_DOUBLE_EQ(Class(r, "apple").iou, 0.75);
  EXPECT_DOUBLE_EQ(Class(r, "apple").accuracy, 1.0);
  EXPECT_EQ(Class(r, "apple").frames, 2);
  EXPECT_DOUBLE_EQ(Class(r, "banana").iou, 0.0);
  EXPECT_DOUBLE_EQ(Class(r, "banana").accuracy, 0.0);
  EXPECT_EQ(Class(r, "banana").frames, 1);
  EXPECT_TRUE(r.amodal.empty());  // no scene.json: no partly hidden object
  const nlohmann::json j = ReadJsonFile(root_ / "eval" / "lerf-ovs" / "metrics.json");
  EXPECT_DOUBLE_EQ(j["miou"].get<double>(), 0.5);
  EXPECT_EQ(j["pairs"].get<int>(), 3);

  // The accuracy threshold is strict (IoU > threshold): at 0.5 the (v0, apple) pair no longer
  // passes: mAcc = 1 / 3, apple's accuracy 1 / 2; the IoUs do not change.
  c.Set("eval.acc_iou_threshold", "0.5", "test");
  const EvalResult strict = Evaluate(d_, scene_, c, "lerf-ovs", texts_, root_ / "eval" / "strict");
  EXPECT_DOUBLE_EQ(strict.miou, 0.5);
  EXPECT_DOUBLE_EQ(strict.macc, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(Class(strict, "apple").accuracy, 0.5);
}

TEST_F(EvaluateTest, SemanticSumsPixelsOverViewsAndAveragesThePresentClasses) {
  // Every pixel is predicted apple. Ignored pixels count nowhere: apple is predicted on 12
  // labelled pixels of v0 and 16 of v1 (28), labelled on 8 + 4 = 12, all of them hit:
  //   apple IoU 12 / (12 + 28 - 12) = 3 / 7, recall 12 / 12 = 1;
  //   banana (4 pixels) and cherry (12) IoU 0, recall 0; durian is absent and left out.
  // mIoU = (3/7 + 0 + 0) / 3 = 1/7, mAcc = (1 + 0 + 0) / 3 = 1/3.
  Config c;
  const EvalResult r = Evaluate(d_, scene_, c, "semantic", texts_, root_ / "eval" / "semantic");
  EXPECT_EQ(r.pairs, 2);
  ASSERT_EQ(r.classes.size(), 3u);
  EXPECT_DOUBLE_EQ(Class(r, "apple").iou, 3.0 / 7.0);
  EXPECT_DOUBLE_EQ(Class(r, "apple").accuracy, 1.0);
  EXPECT_EQ(Class(r, "apple").frames, 2);
  EXPECT_DOUBLE_EQ(Class(r, "banana").iou, 0.0);
  EXPECT_EQ(Class(r, "banana").frames, 1);
  EXPECT_DOUBLE_EQ(Class(r, "cherry").accuracy, 0.0);
  EXPECT_EQ(Class(r, "cherry").frames, 1);
  EXPECT_NEAR(r.miou, 1.0 / 7.0, 1e-15);
  EXPECT_NEAR(r.macc, 1.0 / 3.0, 1e-15);
  const nlohmann::json j = ReadJsonFile(root_ / "eval" / "semantic" / "metrics.json");
  EXPECT_EQ(j["classes"].size(), 3u);
  EXPECT_NEAR(j["miou"].get<double>(), 1.0 / 7.0, 1e-15);
}

}  // namespace
}  // namespace sg
