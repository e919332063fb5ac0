#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "core/mask_hierarchy.h"
#include "losses/kernels/contrastive.h"
#include "losses/plugins/contrastive_losses.h"

namespace sg {
namespace {

// stage1.contrastive_precision double: a float render's loss and gradient are those of the
// contrast in double on the same features (converted), and close to the float contrast's.
TEST(ContrastivePrecision, DoubleComputesTheFloatRendersLossInDouble) {
  const int W = 34, H = 21, D = 2;
  std::vector<cv::Mat> rects;
  for (const cv::Rect& r : {cv::Rect(0, 0, 17, 21), cv::Rect(2, 2, 8, 8), cv::Rect(17, 0, 17, 21),
                            cv::Rect(20, 10, 10, 9)}) {
    cv::Mat m = cv::Mat::zeros(H, W, CV_8U);
    m(r).setTo(1);
    rects.push_back(m);
  }
  MaskHierarchyOptions mo;
  mo.min_patch_pixels = 4;
  const MaskHierarchy masks = BuildMaskHierarchy(rects, mo);
  std::mt19937 rng(4);
  std::normal_distribution<float> n(0, 1);
  std::vector<float> features(static_cast<size_t>(D) * W * H);
  for (float& f : features) f = n(rng);
  ViewRender<float> render;
  render.width = W;
  render.height = H;
  render.hierarchical = features.data();
  render.hierarchical_dim = D;
  ViewSupervision supervision;
  supervision.masks = &masks;

  ContrastiveOptions o;
  const ContrastiveViewLoss in_float(ContrastiveViewLoss::Field::kHierarchical, o);
  o.double_precision = true;
  const ContrastiveViewLoss in_double(ContrastiveViewLoss::Field::kHierarchical, o);
  std::vector<float> g_float(features.size(), 0.0f), g_double(features.size(), 0.0f);
  ViewRenderGradient<float> gf, gd;
  gf.hierarchical = g_float.data();
  gd.hierarchical = g_double.data();
  const double l_float = in_float.Evaluate(render, supervision, 2.0, &gf);
  const double l_double = in_double.Evaluate(render, supervision, 2.0, &gd);

  // The reference: the kernel in double on the same features.
  ContrastiveGroups groups;
  groups.group_of_pixel = masks.patch_ids.ptr<int32_t>();
  groups.num_groups = masks.num_patches;
  groups.levels = CorrelationLevels(masks.correlation);
  groups.level_weight_base = o.level_weight_base;
  groups.temperature_min = o.temperature_min;
  groups.temperature_max = o.temperature_max;
  const std::vector<double> f64(features.begin(), features.end());
  std::vector<double> g64(features.size(), 0.0);
  const double reference = ContrastiveLoss(f64.data(), D, W * H, groups, 2.0, g64.data());
  EXPECT_EQ(l_double, reference);
  for (size_t k = 0; k < g64.size(); ++k) EXPECT_EQ(g_double[k], static_cast<float>(g64[k])) << k;
  EXPECT_NEAR(l_float, reference, 1e-5 * reference);
  double worst = 0, largest = 0;
  for (size_t k = 0; k < g64.size(); ++k) {
    worst = std::max(worst, std::abs(double(g_float[k]) - g64[k]));
    largest = std::max(largest, std::abs(g64[k]));
  }
  EXPECT_GT(largest, 0.0);
  EXPECT_LT(worst, 1e-4 * largest);
}

}  // namespace
}  // namespace sg
