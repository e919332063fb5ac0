#include "losses/kernels/contrastive.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <random>

#include "tests/gradient_check.h"

namespace sg {
namespace {

using testing::FunctionCost;

// Five pixels of 2-d features, planar (channel 0 of every pixel, then channel 1):
//   t0 = (3, 0), t1 = (0.3, 0.4) in group 0; t2 = (0, 2), t3 = (0, 1) in group 1; t4 unlabelled.
// Normalised: (1, 0), (0.6, 0.8); (0, 1), (0, 1). Group 2 has no pixels.
// Prototypes: u0 = (0.8, 0.4), u1 = (0, 1). Temperatures (the OmniSeg3D rule):
//   phi_0 = 10 (|t0 - u0| + |t1 - u0|) / (2 log 12) = 10 * 2 sqrt(0.2) / (2 log 12) = 1.7997199,
//   phi_1 = 0 (both pixels on the prototype).
// Logits f_t . u_q / tau_q: every pixel of group 0 has f . u0 = 0.8; f . u1 = 0, 0.8 for t0, t1;
// group 1's pixels have f . u0 = 0.4, f . u1 = 1. With one level per group, L^t = log(1 +
// e^(z_other
// - z_own)), averaged over each group's pixels, then over the two groups with pixels.
const std::vector<double> kFeatures = {3, 0.3, 0, 0, 5, /* channel 1 */ 0, 0.4, 2, 1, -7};
const std::vector<int32_t> kGroups = {0, 0, 1, 1, -1};

double Loss(double temperature_min, double temperature_max, std::vector<double>* gradient = nullptr,
            double weight = 1.0) {
  ContrastiveGroups g;
  g.group_of_pixel = kGroups.data();
  g.num_groups = 3;
  g.levels = SingleLevels(3);
  g.temperature_min = temperature_min;
  g.temperature_max = temperature_max;
  return ContrastiveLoss(kFeatures.data(), 2, 5, g, weight, gradient ? gradient->data() : nullptr);
}

TEST(ContrastiveLoss, HandComputedValueWithBothTemperaturesClamped) {
  // Defaults [0.5, 1]: tau_0 = 1 (phi_0 = 1.80 clamped down), tau_1 = 0.5 (phi_1 = 0 clamped up).
  //   t0: z = (0.8 / 1, 0 / 0.5):   log(1 + e^(0 - 0.8))   = 0.3711007
  //   t1: z = (0.8 / 1, 0.8 / 0.5): log(1 + e^(1.6 - 0.8)) = 1.1711007
  //   t2, t3: z = (0.4 / 1, 1 / 0.5): log(1 + e^(0.4 - 2)) = 0.1839007
  //   loss = ((0.3711007 + 1.1711007) / 2 + 0.1839007) / 2 = 0.4775007
  EXPECT_NEAR(Loss(0.5, 1.0), 0.4775007034180583, 1e-9);
}

TEST(ContrastiveLoss, HandComputedValueWithTheTemperatureOfTheSpread) {
  // Range [0.1, 2]: tau_0 = phi_0 = 1.7997199 itself, tau_1 = 0.1.
  //   t0: log(1 + e^(0 - 0.8 / 1.7997199)) = 0.4953887
  //   t1: log(1 + e^(0.8 / 0.1 - 0.8 / 1.7997199)) = 7.5560095
  //   t2, t3: log(1 + e^(0.4 / 1.7997199 - 1 / 0.1)) = 5.6698e-5
  //   loss = ((0.4953887 + 7.5560095) / 2 + 5.6698e-5) / 2 = 2.0128779
  EXPECT_NEAR(Loss(0.1, 2.0), 2.0128778961705427, 1e-9);
  // phi_0 = 1.79972 sets tau_0 whenever the range holds it: a maximum just above it changes
  // nothing, one below it clamps tau_0. The spread-free group takes the minimum.
  EXPECT_NEAR(Loss(0.1, 1.7998), Loss(0.1, 2.0), 1e-12);
  EXPECT_GT(std::abs(Loss(0.1, 1.7) - Loss(0.1, 2.0)), 1e-3);
  EXPECT_GT(std::abs(Loss(0.2, 2.0) - Loss(0.1, 2.0)), 1e-3);
  // min = max fixes every temperature, here tau = 1 for both groups:
  //   t0: log(1 + e^-0.8), t1: log(1 + e^0) = log 2, t2, t3: log(1 + e^(0.4 - 1)).
  const double fixed =
      ((std::log1p(std::exp(-0.8)) + std::log(2.0)) / 2 + std::log1p(std::exp(-0.6))) / 2;
  EXPECT_NEAR(Loss(1.0, 1.0), fixed, 1e-12);
}

TEST(ContrastiveLoss, HierarchicalLevelsTakeTheMaxOfTheLevelAbove) {
  // Features t0 = (1, 0), t1 = (0, 1) in patch 0; t2 = t3 = (0, 1) in patch 1; tau fixed at 1.
  // u0 = (0.5, 0.5), u1 = (0, 1). Patch 0's levels: {0}, then {1} weighted 1/5.
  //   t0: z = (0.5, 0): L(0) = log(1 + e^-0.5) = a = 0.4740770, L(1) = log(1 + e^0.5) = b
  //       = 0.9740770; l = a + 0.2 max(b, a) = a + 0.2 b.
  //   t1: z = (0.5, 1): L(0) = b, L(1) = a < L(0), so level 2 takes L(0): l = b + 0.2 b.
  //   t2, t3 (patch 1, one level): z = (0.5, 1): l = a.
  //   loss = ((a + 1.4 b) / 2 + a) / 2 = 0.6964847
  const std::vector<double> f = {1, 0, 0, 0, /* channel 1 */ 0, 1, 1, 1};
  const std::vector<int32_t> groups = {0, 0, 1, 1};
  ContrastiveGroups g;
  g.group_of_pixel = groups.data();
  g.num_groups = 2;
  g.levels = {{{0}, {1}}, {{1}}};
  g.temperature_min = g.temperature_max = 1.0;
  EXPECT_NEAR(ContrastiveLoss(f.data(), 2, 4, g, 1.0, static_cast<double*>(nullptr)),
              0.6964846825981174, 1e-9);
  // A base of 2 weighs level 2 by 1/2: l = a + b / 2 for t0, b + b / 2 for t1.
  g.level_weight_base = 2.0;
  const double a = std::log1p(std::exp(-0.5)), b = std::log1p(std::exp(0.5));
  EXPECT_NEAR(ContrastiveLoss(f.data(), 2, 4, g, 1.0, static_cast<double*>(nullptr)),
              ((a + 0.5 * b + 1.5 * b) / 2 + a) / 2, 1e-12);
}

TEST(ContrastiveLoss, GradientIsAddedWeightedAndZeroOffTheGroups) {
  std::vector<double> once(10, 0.0), twice(10, 1.0);
  Loss(1.0, 1.0, &once);
  Loss(1.0, 1.0, &twice, 2.0);
  for (int k = 0; k < 10; ++k) EXPECT_NEAR(twice[k], 1.0 + 2.0 * once[k], 1e-15) << k;
  EXPECT_EQ(once[4], 0.0);  // the unlabelled pixel, channel 0
  EXPECT_EQ(once[9], 0.0);  // and channel 1
  EXPECT_NE(once[0], 0.0);
}

// Random features with three groups, a few unlabelled pixels and hierarchical levels.
// Small steps: the max over the level above is a kink that Ridders' default first step (1e-2 of
// the value) can cross.
ceres::NumericDiffOptions SmallSteps() {
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;
  return numeric;
}

struct RandomGroups {
  int dim = 3, pixels = 14;
  std::vector<double> features;
  std::vector<int32_t> group_of_pixel;
  ContrastiveGroups groups;

  RandomGroups(unsigned seed, double temperature_min, double temperature_max) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, 1);
    for (int t = 0; t < pixels; ++t) group_of_pixel.push_back(t % 4 == 3 ? -1 : t % 3);
    features.resize(static_cast<size_t>(dim) * pixels);
    for (int t = 0; t < pixels; ++t)
      for (int c = 0; c < dim; ++c)
        features[c * pixels + t] = n(rng) + (group_of_pixel[t] == c ? 1.5 : 0.0);
    groups.group_of_pixel = group_of_pixel.data();
    groups.num_groups = 3;
    Eigen::MatrixXi correlation(3, 3);
    correlation << 3, 2, 1,  //
        2, 2, 1,             //
        1, 1, 1;
    groups.levels = CorrelationLevels(correlation);
    groups.temperature_min = temperature_min;
    groups.temperature_max = temperature_max;
  }
  // `wrong` scales one entry of the gradient (the negative control).
  FunctionCost Cost(bool wrong = false) const {
    return FunctionCost(
        {dim * pixels}, [this, wrong](const double* const* p, double* residual, double** j) {
          if (j) std::fill_n(j[0], dim * pixels, 0.0);
          residual[0] = ContrastiveLoss(p[0], dim, pixels, groups, 1.0, j ? j[0] : nullptr);
          if (j && wrong) j[0][5] *= 1.01;
          return true;
        });
  }
};

TEST(ContrastiveLoss, GradientAgreesWithFiniteDifferencesAtFixedTemperature) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const RandomGroups r(seed, 0.7, 0.7);
    const FunctionCost cost = r.Cost();
    testing::ExpectGradientCheckerAgrees(cost, {r.features.data()}, SmallSteps(), 1e-6, 1e-10);
  }
}

TEST(ContrastiveLoss, GradientCheckCatchesAWrongEntry) {
  const RandomGroups r(1, 0.7, 0.7);
  const FunctionCost cost = r.Cost(/*wrong=*/true);
  const std::vector<std::string> failures =
      testing::GradientCheckFailures(cost, {r.features.data()}, SmallSteps(), 1e-6, 1e-10);
  ASSERT_EQ(failures.size(), 2u);  // the entry, then the count
  EXPECT_NE(failures[0].find("block 0 entry 5:"), std::string::npos) << failures[0];
}

TEST(ContrastiveLoss, TemperatureIsDetachedFromTheGradient) {
  // With the temperatures free to follow the spread, the loss also changes through them, which
  // the gradient leaves out: finite differences disagree with it.
  const RandomGroups r(1, 0.01, 100.0);
  const FunctionCost cost = r.Cost();
  EXPECT_FALSE(
      testing::GradientCheckFailures(cost, {r.features.data()}, SmallSteps(), 1e-6, 1e-10).empty());
}

TEST(ContrastiveLoss, BitIdenticalWithOneAndTwoThreads) {
  // 1500 labelled pixels: three chunks of 512.
  const int dim = 4, pixels = 1500;
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0, 1);
  std::vector<float> f(static_cast<size_t>(dim) * pixels);
  for (float& v : f) v = n(rng);
  std::vector<int32_t> groups(pixels);
  for (int t = 0; t < pixels; ++t) groups[t] = t % 7;
  ContrastiveGroups g;
  g.group_of_pixel = groups.data();
  g.num_groups = 7;
  g.levels = SingleLevels(7);
  auto run = [&](int threads, std::vector<float>* gradient) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    gradient->assign(f.size(), 0.0f);
    return ContrastiveLoss(f.data(), dim, pixels, g, 1.0, gradient->data());
  };
  std::vector<float> g1, g2;
  const double l1 = run(1, &g1), l2 = run(2, &g2);
  EXPECT_EQ(std::memcmp(&l1, &l2, sizeof(double)), 0);
  EXPECT_EQ(g1, g2);
}

// 2000 pixels of 4-d features in 9 groups (group of pixel t: t % 9, none for t % 10 == 9).
struct ManyPixels {
  int dim = 4, pixels = 2000;
  std::vector<double> f;
  std::vector<int32_t> groups;
  ManyPixels() {
    std::mt19937 rng(8);
    std::normal_distribution<double> n(0, 1);
    for (int t = 0; t < pixels; ++t) groups.push_back(t % 10 == 9 ? -1 : t % 9);
    f.resize(static_cast<size_t>(dim) * pixels);
    for (int t = 0; t < pixels; ++t)
      for (int c = 0; c < dim; ++c) f[c * pixels + t] = n(rng) + (groups[t] % dim == c ? 1.0 : 0.0);
  }
  double Loss(const std::vector<int32_t>& group_of_pixel, double fraction, uint64_t seed,
              std::vector<double>* gradient = nullptr) const {
    ContrastiveGroups g;
    g.group_of_pixel = group_of_pixel.data();
    g.num_groups = 9;
    g.levels = SingleLevels(9);
    g.temperature_min = g.temperature_max = 0.7;
    g.sample = {fraction, seed};
    if (gradient) gradient->assign(f.size(), 0.0);
    return ContrastiveLoss(f.data(), dim, pixels, g, 1.0, gradient ? gradient->data() : nullptr);
  }
};

TEST(ContrastiveLoss, SampledPixelsAreTheLossOfTheSampleAlone) {
  const ManyPixels m;
  std::vector<double> gradient;
  const double sampled = m.Loss(m.groups, 0.25, 42, &gradient);
  // The pixels the sample took are those with a gradient; the full loss over only them agrees.
  std::vector<int32_t> only_sampled = m.groups;
  int taken = 0;
  for (int t = 0; t < m.pixels; ++t) {
    bool any = false;
    for (int c = 0; c < m.dim; ++c) any = any || gradient[c * m.pixels + t] != 0.0;
    if (!any) only_sampled[t] = -1;
    taken += any;
  }
  EXPECT_NEAR(taken, 0.25 * 0.9 * m.pixels, 60);  // about a quarter of the labelled pixels
  EXPECT_NEAR(sampled, m.Loss(only_sampled, 1.0, 0), 1e-12);
  EXPECT_EQ(sampled, m.Loss(m.groups, 0.25, 42));  // the same seed, the same sample
  EXPECT_NE(sampled, m.Loss(m.groups, 0.25, 43));
}

TEST(ContrastiveLoss, SampledLossEstimatesTheFullOne) {
  const ManyPixels m;
  const double full = m.Loss(m.groups, 1.0, 0);
  double mean = 0;
  const int seeds = 40;
  for (int s = 0; s < seeds; ++s) mean += m.Loss(m.groups, 0.3, 1000 + s) / seeds;
  EXPECT_NEAR(mean, full, 0.03 * full);
}

TEST(ContrastiveLoss, NoLabelledPixelOrOneGroupGivesZero) {
  const std::vector<double> f = {1, 2, 3, 4};
  const std::vector<int32_t> none = {-1, -1}, one = {0, 0};
  ContrastiveGroups g;
  g.num_groups = 1;
  g.levels = SingleLevels(1);
  g.group_of_pixel = none.data();
  EXPECT_EQ(ContrastiveLoss(f.data(), 2, 2, g, 1.0, static_cast<double*>(nullptr)), 0.0);
  g.group_of_pixel = one.data();  // a softmax over one prototype: log 1
  EXPECT_NEAR(ContrastiveLoss(f.data(), 2, 2, g, 1.0, static_cast<double*>(nullptr)), 0.0, 1e-15);
}

}  // namespace
}  // namespace sg
