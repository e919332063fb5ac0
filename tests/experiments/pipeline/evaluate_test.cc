// The evaluation's numbers on inputs small enough to compute by hand: MaskIoU, the class tallies,
// and how Evaluate turns per-pair IoUs (lerf-ovs), per-pixel labels (semantic, scannet) and mesh
// vertices (scannet-3d) into its means, on a hand-built scene whose renders are known exactly.
#include "experiments/pipeline/evaluate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/io/image.h"
#include "core/io/json_file.h"
#include "core/io/scannet.h"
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

TEST(ClassTally, IgnoresTruthOutsideTheClassesAndCountsEveryPredictionElse) {
  // Truth / prediction over 3 classes: (0,0) (0,1) (1,1) (2,-1) (255,0) (-1,2).
  ClassTally t(3);
  for (const auto& [truth, predicted] :
       std::vector<std::pair<int, int>>{{0, 0}, {0, 1}, {1, 1}, {2, -1}, {255, 0}, {-1, 2}})
    t.Add(truth, predicted);
  // Class 0: truth 2, predicted 1, hit 1: IoU 1/2, recall 1/2. Class 1: truth 1, predicted 2, hit
  // 1: IoU 1/2, recall 1. Class 2: truth 1, no prediction counted: IoU 0, recall 0.
  const std::vector<ClassScore> s = t.Scores({"a", "b", "c"});
  ASSERT_EQ(s.size(), 3u);
  EXPECT_DOUBLE_EQ(s[0].iou, 0.5);
  EXPECT_DOUBLE_EQ(s[0].accuracy, 0.5);
  EXPECT_EQ(s[0].frames, 2);
  EXPECT_DOUBLE_EQ(s[1].iou, 0.5);
  EXPECT_DOUBLE_EQ(s[1].accuracy, 1.0);
  EXPECT_DOUBLE_EQ(s[2].iou, 0.0);
  double miou = 0, macc = 0;
  MeanScores(s, &miou, &macc);
  EXPECT_DOUBLE_EQ(miou, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(macc, 0.5);
}

TEST(VertexLabels, OpenGaussiansSubsets) {
  const std::vector<ClassSubset>& s = OpenGaussianSubsets();
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].nyu40.size(), 19u);
  EXPECT_EQ(s[1].nyu40.size(), 15u);
  EXPECT_EQ(s[2].nyu40.size(), 10u);
  const std::vector<std::string> ten = s[2].Names();
  EXPECT_EQ(ten, (std::vector<std::string>{"wall", "floor", "bed", "chair", "sofa", "table", "door",
                                           "window", "bookshelf", "toilet"}));
  for (const std::string& name : s[0].Names()) EXPECT_NE(name, "otherfurniture");
  for (const std::string& name : s[1].Names())
    for (const char* dropped : {"picture", "refrigerator", "shower curtain", "bathtub"})
      EXPECT_NE(name, dropped);
}

TEST(VertexLabels, NearestPointsBestClassAndScores) {
  EXPECT_EQ(
      NearestPoints({{0, 0, 0.9f}, {5, 5, 5}, {0, 0, -1}}, {{0, 0, 1}, {0, 0, -2}, {4, 4, 4}}),
      (std::vector<int>{0, 2, 1}));
  RowMatrix<float> features(2, 2), classes(3, 2);
  features << 1, 0, 0.6f, 0.8f;
  classes << 0, 1, 1, 0, -1, 0;
  EXPECT_EQ(BestClass(features, classes), (std::vector<int>{1, 0}));
  // Subset {wall 1, floor 2}: truth wall, wall, floor, chair (ignored), 0 (ignored); predicted
  // (subset indices) wall, floor, floor, wall, wall. Wall: truth 2, predicted 1, hit 1: IoU 1/2,
  // recall 1/2; floor: truth 1, predicted 2, hit 1: IoU 1/2, recall 1.
  const ClassSubset subset{"two", {1, 2}};
  const SubsetScore s = ScoreVertices({1, 1, 2, 5, 0}, {0, 1, 1, 0, 0}, subset);
  EXPECT_EQ(s.vertices, 3);
  ASSERT_EQ(s.classes.size(), 2u);
  EXPECT_EQ(s.classes[0].name, "wall");
  EXPECT_DOUBLE_EQ(s.miou, 0.5);
  EXPECT_DOUBLE_EQ(s.macc, 0.75);
}

// The scannet protocols on the hand-built scene: the same views, as a ScanNet scene with raw
// label ids, and a mesh about the two anchors.
class ScanNetEvaluateTest : public EvaluateTest {
 protected:
  void SetUp() override {
    EvaluateTest::SetUp();
    ScanNetParts parts;
    parts.label_dir = d_.root / "label-filt";
    // Raw 1 wall, 2 chair, 3 floor; 999 is not in the tsv.
    parts.nyu40_of_raw = {{1, 1}, {2, 5}, {3, 2}};
    // v0: wall on the left two columns (8), chair top right (4), raw 999 bottom right (4);
    // v1: wall on the top row (4), floor below (12): the semantic test's labels.
    cv::Mat r0(4, 4, CV_16U, cv::Scalar(1)), r1(4, 4, CV_16U, cv::Scalar(3));
    r0(cv::Rect(2, 0, 2, 2)).setTo(2);
    r0(cv::Rect(2, 2, 2, 2)).setTo(999);
    r1(cv::Rect(0, 0, 4, 1)).setTo(1);
    WritePng(parts.label_dir / "v0.png", r0);
    WritePng(parts.label_dir / "v1.png", r1);
    // Vertices: two at the front anchor (SuperG 0), three at the one behind (SuperG 1), and one
    // unannotated.
    ScanNetMesh mesh;
    mesh.points = {{0, 0, 2.1f},  {0, 0, 1.9f},  {0, 0, -5},
                   {0, 0, -4.8f}, {0, 0, -5.2f}, {0.1f, 0, 2}};
    mesh.labels = {1, 5, 2, 39, 11, 0};  // wall, chair, floor, otherfurniture, picture, none
    mesh.colors.assign(mesh.points.size(), Eigen::Vector3f(0.5f, 0.5f, 0.5f));
    parts.mesh_labels = d_.root / "scene_vh_clean_2.labels.ply";
    WriteScanNetMesh(parts.mesh_labels, mesh);
    d_.scannet = parts;
    ClassMap map;
    map.classes.assign(ScanNetClassNames().begin(), ScanNetClassNames().end());
    d_.class_map = map;
    // Text features: wall (1, 0), floor (0, 1), every other class (-1, 0), so that SuperG 0
    // (1, 0) is wall and SuperG 1 (0, 1) floor in every subset.
    scannet_texts_.names.assign(ScanNetClassNames().begin(), ScanNetClassNames().end());
    scannet_texts_.embeddings.resize(kScanNetClasses, 2);
    for (int c = 0; c < kScanNetClasses; ++c)
      scannet_texts_.embeddings.row(c) << (c == 1   ? 0.0f
                                           : c == 0 ? 1.0f
                                                    : -1.0f),
          (c == 1 ? 1.0f : 0.0f);
  }
  TextFeatures scannet_texts_;
};

TEST_F(ScanNetEvaluateTest, ScanNetIsTheSemanticProtocolOnLabelFilt) {
  // Every pixel is predicted wall; the raw-999 pixels count nowhere. As the semantic test: wall
  // IoU 12 / 28 = 3/7, recall 1; chair and floor 0. mIoU 1/7, mAcc 1/3.
  Config c;
  ::testing::internal::CaptureStderr();
  const EvalResult r =
      Evaluate(d_, scene_, c, "scannet", scannet_texts_, root_ / "eval" / "scannet");
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_EQ(r.classes.size(), 3u);
  EXPECT_DOUBLE_EQ(Class(r, "wall").iou, 3.0 / 7.0);
  EXPECT_DOUBLE_EQ(Class(r, "wall").accuracy, 1.0);
  EXPECT_DOUBLE_EQ(Class(r, "chair").iou, 0.0);
  EXPECT_DOUBLE_EQ(Class(r, "floor").accuracy, 0.0);
  EXPECT_NEAR(r.miou, 1.0 / 7.0, 1e-15);
  EXPECT_NEAR(r.macc, 1.0 / 3.0, 1e-15);
  EXPECT_EQ(r.unmapped_label_pixels, 4);
  EXPECT_NE(err.find("999"), std::string::npos) << err;
  const nlohmann::json j = ReadJsonFile(root_ / "eval" / "scannet" / "metrics.json");
  EXPECT_EQ(j["protocol"], "scannet");
  EXPECT_EQ(j["unmapped_label_pixels"].get<int>(), 4);

  // OpenGaussian's text_features.json spells shower curtain the NYU40 way; either is found.
  TextFeatures nyu40_spelling = scannet_texts_;
  nyu40_spelling.names[15] = "showercurtain";
  EXPECT_NEAR(Evaluate(d_, scene_, c, "scannet", nyu40_spelling, root_ / "eval" / "spelling").miou,
              1.0 / 7.0, 1e-15);
  // A class without a text embedding is named.
  TextFeatures missing = scannet_texts_.Subset({"wall", "floor"}, "test");
  ExpectError([&] { Evaluate(d_, scene_, c, "scannet", missing, root_ / "eval" / "missing"); },
              "'cabinet'");
  // A scene that is not ScanNet's is refused.
  Dataset plain = d_;
  plain.scannet.reset();
  ExpectError([&] { Evaluate(plain, scene_, c, "scannet", scannet_texts_, root_ / "eval" / "x"); },
              "--protocol", "ScanNet scene");
}

TEST_F(ScanNetEvaluateTest, ScanNet3dScoresTheVerticesPerSubset) {
  // Vertices at the front anchor are predicted wall, those behind floor; otherfurniture (not in
  // any subset) and the unannotated vertex are ignored.
  // 19 classes: wall truth {0} predicted {0, 1}: IoU 1/2, recall 1; chair truth {1}: 0, 0;
  //   floor truth {2} predicted {2, 4}: IoU 1/2, recall 1; picture truth {4}: 0, 0.
  //   mIoU (1/2 + 0 + 1/2 + 0) / 4 = 1/4, mAcc 2/4.
  // 15 and 10 classes: picture is not in them, so vertex 4 is ignored: floor IoU 1;
  //   mIoU (1/2 + 0 + 1) / 3 = 1/2, mAcc 2/3.
  Config c;
  const EvalResult r = Evaluate(d_, scene_, c, "scannet-3d", scannet_texts_, root_ / "eval" / "3d");
  ASSERT_EQ(r.subsets.size(), 3u);
  EXPECT_EQ(r.subsets[0].name, "19 classes");
  EXPECT_EQ(r.subsets[0].vertices, 4);
  EXPECT_DOUBLE_EQ(r.subsets[0].miou, 0.25);
  EXPECT_DOUBLE_EQ(r.subsets[0].macc, 0.5);
  for (int s : {1, 2}) {
    EXPECT_EQ(r.subsets[s].vertices, 3);
    EXPECT_DOUBLE_EQ(r.subsets[s].miou, 0.5);
    EXPECT_DOUBLE_EQ(r.subsets[s].macc, 2.0 / 3.0);
  }
  EXPECT_DOUBLE_EQ(r.miou, 0.25);  // the 19 classes'
  EXPECT_EQ(r.pairs, 6);
  const nlohmann::json j = ReadJsonFile(root_ / "eval" / "3d" / "metrics.json");
  EXPECT_EQ(j["subsets"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["subsets"][2]["miou"].get<double>(), 0.5);
  // The 19 classes' prediction as NYU40 ids on the mesh.
  EXPECT_EQ(ReadScanNetMesh(root_ / "eval" / "3d" / "vertex_classes.ply").labels,
            (std::vector<int>{1, 1, 2, 2, 2, 1}));
  Dataset unlabelled = d_;
  unlabelled.scannet->mesh_labels.clear();
  ExpectError(
      [&] { Evaluate(unlabelled, scene_, c, "scannet-3d", scannet_texts_, root_ / "eval" / "y"); },
      "labels.ply", "missing");
}

}  // namespace
}  // namespace sg
