#include "losses/costs/stage1_view_cost.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/model/neural_gaussians.h"
#include "core/model/stage1_renderer.h"
#include "losses/plugins/contrastive_losses.h"
#include "losses/plugins/photometric_loss.h"
#include "tests/gradient_check.h"
#include "tests/small_stage1_model.h"

namespace sg {
namespace {

// A handful of anchors in front of a 34x21 camera (3 x 2 tiles, partial ones included) with small
// decoders, random features and offsets, a random target and a mask hierarchy built from four
// overlapping rectangles (two objects, each with a part).
struct SmallStage1Scene : testing::SmallStage1Model {
  std::vector<float> target;
  MaskHierarchy masks;

  explicit SmallStage1Scene(unsigned seed) : SmallStage1Model(seed) {
    std::uniform_real_distribution<double> unit(0, 1);
    for (int k = 0; k < 3 * camera.width * camera.height; ++k) target.push_back(float(unit(rng)));
    std::vector<cv::Mat> rects;
    for (const cv::Rect& r : {cv::Rect(0, 0, 17, 21), cv::Rect(2, 2, 8, 8), cv::Rect(17, 0, 17, 21),
                              cv::Rect(20, 10, 10, 9)}) {
      cv::Mat m = cv::Mat::zeros(camera.height, camera.width, CV_8U);
      m(r).setTo(1);
      rects.push_back(m);
    }
    MaskHierarchyOptions mo;
    mo.min_patch_pixels = 4;
    masks = BuildMaskHierarchy(rects, mo);
  }
  std::vector<const double*> Blocks() const { return Stage1Parameters(store); }
  int anchors() const { return AnchorModel::Count(store); }
};

ContrastiveOptions FixedTemperature() {
  // min = max holds tau constant, so the objective is exactly what the gradient differentiates
  // (the OmniSeg3D temperature is detached).
  ContrastiveOptions o;
  o.temperature_min = o.temperature_max = 0.7;
  o.level_weight_base = 3.0;
  return o;
}

void ExpectGradientsMatch(const SmallStage1Scene& s, const std::vector<Stage1ViewCost::Term>& terms,
                          int64_t feature_pixels = 0) {
  Stage1ViewCost::Options options;
  options.double_precision = true;
  options.background = {0.2f, 0.5f, 0.9f};
  options.feature_pixels = feature_pixels;
  Stage1ViewCost cost(s.sizes, s.anchors(), s.camera, &s.target, &s.masks, terms, options);
  cost.set_step(3);
  // Steps small enough not to cross the blend thresholds (see photometric_cost_test.cc). The
  // contrastive losses reach some entries only weakly (|dL/dθ| ~ 1e-8, a covariance-decoder weight
  // seen through the feature maps), where Ridders' estimate carries ~1e-11 of rounding: the floor.
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;
  testing::ExpectGradientCheckerAgrees(cost, s.Blocks(), numeric, 1e-4, 1e-9);
}

TEST(Stage1ViewCost, SceneDrawsGaussiansAndBothObjects) {
  const SmallStage1Scene s(1);
  const float bg[3] = {0, 0, 0};
  const Stage1Image image = RenderStage1Image(s.store, s.camera, bg, true);
  EXPECT_GT(image.gaussians, 8);
  EXPECT_EQ(image.instance.size(), size_t(3) * 34 * 21);
  EXPECT_EQ(s.masks.num_instances, 2);
  EXPECT_GE(s.masks.num_patches, 4);
}

TEST(Stage1ViewCost, PhotometricGradientCheckerPasses) {
  for (unsigned seed : {1u, 2u}) {
    const SmallStage1Scene s(seed);
    PhotometricViewLoss::Options o;
    o.lambda_volume = 50.0;  // large enough for the volume term to matter in the check
    const PhotometricViewLoss loss(o);
    ExpectGradientsMatch(s, {{&loss, 1.0}});
  }
}

TEST(Stage1ViewCost, InstanceContrastiveGradientCheckerPasses) {
  for (unsigned seed : {1u, 2u}) {
    const SmallStage1Scene s(seed);
    const ContrastiveViewLoss loss(ContrastiveViewLoss::Field::kInstance, FixedTemperature());
    ExpectGradientsMatch(s, {{&loss, 1.0}});
  }
}

TEST(Stage1ViewCost, HierarchicalContrastiveGradientCheckerPasses) {
  for (unsigned seed : {1u, 2u}) {
    const SmallStage1Scene s(seed);
    const ContrastiveViewLoss loss(ContrastiveViewLoss::Field::kHierarchical, FixedTemperature());
    ExpectGradientsMatch(s, {{&loss, 1.0}});
  }
}

TEST(Stage1ViewCost, WeightedSumOfAllThreeGradientCheckerPasses) {
  const SmallStage1Scene s(3);
  const PhotometricViewLoss rgb(PhotometricViewLoss::Options{});
  const ContrastiveViewLoss ins(ContrastiveViewLoss::Field::kInstance, FixedTemperature());
  const ContrastiveViewLoss hier(ContrastiveViewLoss::Field::kHierarchical, FixedTemperature());
  ExpectGradientsMatch(s, {{&rgb, 1.0}, {&ins, 0.3}, {&hier, 2.0}});
}

// With stage1.contrastive_pixels the feature channels are blended at the sampled pixels alone:
// the gradient still checks, and value and gradient equal those of a render of every pixel read at
// the same sample (a loss that does not declare it reads the sample alone gets the full render).
TEST(Stage1ViewCost, SampledFeaturePixelsGradientCheckerPasses) {
  const SmallStage1Scene s(5);
  const PhotometricViewLoss rgb(PhotometricViewLoss::Options{});
  const ContrastiveViewLoss ins(ContrastiveViewLoss::Field::kInstance, FixedTemperature());
  const ContrastiveViewLoss hier(ContrastiveViewLoss::Field::kHierarchical, FixedTemperature());
  ExpectGradientsMatch(s, {{&rgb, 1.0}, {&ins, 0.3}, {&hier, 2.0}}, 300);
}

struct FullRenderContrast : ContrastiveViewLoss {
  using ContrastiveViewLoss::ContrastiveViewLoss;
  bool reads_feature_sample() const override { return false; }
};

TEST(Stage1ViewCost, SampledFeatureRenderEqualsTheFullRenderAtTheSample) {
  const SmallStage1Scene s(6);
  const PhotometricViewLoss rgb(PhotometricViewLoss::Options{});
  const ContrastiveViewLoss ins(ContrastiveViewLoss::Field::kInstance, ContrastiveOptions{});
  const ContrastiveViewLoss hier(ContrastiveViewLoss::Field::kHierarchical, ContrastiveOptions{});
  const FullRenderContrast full_hier(ContrastiveViewLoss::Field::kHierarchical,
                                     ContrastiveOptions{});
  Stage1ViewCost::Options options;
  options.feature_pixels = 250;  // of 714
  Stage1ViewCost sampled(s.sizes, s.anchors(), s.camera, &s.target, &s.masks,
                         {{&rgb, 1.0}, {&ins, 1.0}, {&hier, 1.0}}, options);
  Stage1ViewCost full(s.sizes, s.anchors(), s.camera, &s.target, &s.masks,
                      {{&rgb, 1.0}, {&ins, 1.0}, {&full_hier, 1.0}}, options);
  const std::vector<const double*> blocks = s.Blocks();
  const std::vector<int32_t> sizes = Stage1ViewCost::BlockSizes(s.sizes, s.anchors());
  for (int64_t step : {1, 2}) {
    sampled.set_step(step);
    full.set_step(step);
    EXPECT_NEAR(sampled.feature_sample().fraction, 250.0 / 714, 1e-12);
    std::vector<std::vector<double>> ga(sizes.size()), gb(sizes.size());
    std::vector<double*> pa, pb;
    for (size_t k = 0; k < sizes.size(); ++k) {
      ga[k].assign(sizes[k], 0.0);
      gb[k].assign(sizes[k], 0.0);
      pa.push_back(ga[k].data());
      pb.push_back(gb[k].data());
    }
    double ra = 0, rb = 0;
    ASSERT_TRUE(sampled.Evaluate(blocks.data(), &ra, pa.data()));
    ASSERT_TRUE(full.Evaluate(blocks.data(), &rb, pb.data()));
    EXPECT_NEAR(ra, rb, 1e-6 * rb) << "step " << step;
    for (size_t k = 0; k < sizes.size(); ++k) {
      double scale = 0;
      for (double v : gb[k]) scale = std::max(scale, std::abs(v));
      for (int32_t i = 0; i < sizes[k]; ++i)
        ASSERT_NEAR(ga[k][i], gb[k][i], 1e-4 * scale + 1e-12) << "block " << k << " entry " << i;
    }
  }
}

TEST(Stage1ViewCost, FloatTrainingPathAgreesWithDouble) {
  const SmallStage1Scene s(4);
  const PhotometricViewLoss rgb(PhotometricViewLoss::Options{});
  const ContrastiveViewLoss ins(ContrastiveViewLoss::Field::kInstance, ContrastiveOptions{});
  const ContrastiveViewLoss hier(ContrastiveViewLoss::Field::kHierarchical, ContrastiveOptions{});
  const std::vector<Stage1ViewCost::Term> terms = {{&rgb, 1.0}, {&ins, 1.0}, {&hier, 1.0}};
  Stage1ViewCost::Options fast, slow;
  slow.double_precision = true;
  const Stage1ViewCost a(s.sizes, s.anchors(), s.camera, &s.target, &s.masks, terms, fast);
  const Stage1ViewCost b(s.sizes, s.anchors(), s.camera, &s.target, &s.masks, terms, slow);
  const std::vector<const double*> blocks = s.Blocks();
  double ra = 0, rb = 0;
  ASSERT_TRUE(a.Evaluate(blocks.data(), &ra, nullptr));
  ASSERT_TRUE(b.Evaluate(blocks.data(), &rb, nullptr));
  EXPECT_NEAR(ra, rb, 1e-5 * rb);
}

TEST(Stage1ViewCost, ContrastLossIsLowerForSeparatedFeatures) {
  // Two groups of 4 pixels with 2-d features: separated prototypes score below mixed ones.
  const std::vector<int32_t> groups = {0, 0, 0, 0, 1, 1, 1, 1};
  ContrastiveGroups g;
  g.group_of_pixel = groups.data();
  g.num_groups = 2;
  g.levels = SingleLevels(2);
  const std::vector<double> separated = {1, 1, 1, 1, 0, 0, 0, 0, /* channel 1 */ 0,
                                         0, 0, 0, 1, 1, 1, 1};
  const std::vector<double> mixed = {1, 0, 1, 0, 0, 1, 0, 1, 0, 1, 0, 1, 1, 0, 1, 0};
  EXPECT_LT(ContrastiveLoss(separated.data(), 2, 8, g, 1.0, static_cast<double*>(nullptr)),
            ContrastiveLoss(mixed.data(), 2, 8, g, 1.0, static_cast<double*>(nullptr)));
}

TEST(Stage1ViewCost, CorrelationLevelsOrderPatchesByCorrelation) {
  Eigen::MatrixXi c(3, 3);
  c << 3, 2, 0,  //
      2, 2, 0,   //
      0, 0, 1;
  const auto levels = CorrelationLevels(c);
  ASSERT_EQ(levels[0].size(), 2u);
  EXPECT_EQ(levels[0][0], std::vector<int>{0});
  EXPECT_EQ(levels[0][1], std::vector<int>{1});
  // Patch 1 shares both its masks with patch 0: they are one level.
  ASSERT_EQ(levels[1].size(), 1u);
  EXPECT_EQ(levels[1][0], (std::vector<int>{0, 1}));
  EXPECT_EQ(levels[2], (std::vector<std::vector<int>>{{2}}));
}

TEST(Stage1ViewCost, FrustumCullingKeepsOnlyAnchorsThatCanReachTheImage) {
  raster::RasterCamera cam;
  cam.width = 40;
  cam.height = 30;
  cam.fx = cam.fy = 40;
  cam.cx = 20;
  cam.cy = 15;
  // In view; behind the camera; far to the side with a small scale; just outside with a large one.
  const std::vector<double> positions = {0, 0, 3, 0, 0, -3, 30, 0, 3, 1.8, 0, 3};
  const std::vector<double> offsets(4 * 3, 0.0);
  std::vector<double> scaling(4 * 6, std::log(0.01));
  std::fill_n(&scaling[18], 6, std::log(0.2));
  EXPECT_EQ(FrustumCullAnchors(cam, 4, positions.data(), offsets.data(), scaling.data(), 1),
            (std::vector<int>{0, 3}));
}

}  // namespace
}  // namespace sg
