#include "losses/costs/photometric_cost.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rasterizer/spherical_harmonics.h"

namespace sg {
namespace {

struct SmallScene {
  raster::RasterCamera camera;
  int count = 9, degree = 1;
  std::vector<double> means, scales, rotations, logits, sh_dc, sh_rest;
  std::vector<float> target;

  explicit SmallScene(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1), unit(0, 1);
    std::normal_distribution<double> n(0, 1);
    camera.width = 34;
    camera.height = 21;  // 3 x 2 tiles, partial ones included
    camera.fx = camera.fy = 30;
    camera.cx = 17;
    camera.cy = 10.5f;
    for (int i = 0; i < count; ++i) {
      for (double v : {0.8 * u(rng), 0.5 * u(rng), 2.5 + unit(rng)}) means.push_back(v);
      for (int k = 0; k < 3; ++k) scales.push_back(std::log(0.15) + 0.3 * n(rng));
      for (int k = 0; k < 4; ++k) rotations.push_back(n(rng));
      logits.push_back(n(rng));
      for (int k = 0; k < 3; ++k) sh_dc.push_back(0.5 * n(rng));
      for (int k = 0; k < 3 * (raster::ShCoefficients(degree) - 1); ++k)
        sh_rest.push_back(0.3 * n(rng));
    }
    for (int k = 0; k < 3 * camera.width * camera.height; ++k)
      target.push_back(static_cast<float>(unit(rng)));
  }
  std::vector<const double*> Blocks() const {
    return {means.data(),  scales.data(), rotations.data(),
            logits.data(), sh_dc.data(),  sh_rest.data()};
  }
};

TEST(PhotometricCost, GradientCheckerPassesInDoublePrecision) {
  // (Seed 2 puts two Gaussians at one depth, where the blend order, and so the objective, jumps.)
  for (unsigned seed : {1u, 3u, 5u}) {
    const SmallScene s(seed);
    PhotometricCost::Options options;
    options.double_precision = true;
    PhotometricCost cost(s.count, s.degree, s.camera, s.target, options);
    // GradientChecker differentiates with Ridders' method, which extrapolates from an initial step
    // (1e-2 of the parameter by default). The objective jumps where a pixel crosses 3DGS's blend
    // thresholds (alpha 1/255, transmittance 1e-4), so the steps start small enough not to.
    ceres::NumericDiffOptions numeric;
    numeric.ridders_relative_initial_step_size = 1e-6;
    const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
    ceres::GradientChecker checker(&cost, no_manifolds, numeric);
    ceres::GradientChecker::ProbeResults results;
    const std::vector<const double*> blocks = s.Blocks();
    EXPECT_TRUE(checker.Probe(blocks.data(), 1e-4, &results)) << results.error_log;
    EXPECT_LT(results.maximum_relative_error, 1e-4);
  }
}

TEST(PhotometricCost, FloatPathAgreesWithDoublePath) {
  const SmallScene s(3);
  PhotometricCost::Options options;
  PhotometricCost fast(s.count, s.degree, s.camera, s.target, options);
  options.double_precision = true;
  PhotometricCost exact(s.count, s.degree, s.camera, s.target, options);
  const std::vector<const double*> blocks = s.Blocks();
  const std::vector<int32_t> sizes = PhotometricCost::BlockSizes(s.count, s.degree);
  std::vector<std::vector<double>> j_fast, j_exact;
  std::vector<double*> p_fast, p_exact;
  for (int32_t n : sizes) {
    j_fast.emplace_back(n);
    j_exact.emplace_back(n);
  }
  for (size_t b = 0; b < sizes.size(); ++b) {
    p_fast.push_back(j_fast[b].data());
    p_exact.push_back(j_exact[b].data());
  }
  double r_fast, r_exact;
  ASSERT_TRUE(fast.Evaluate(blocks.data(), &r_fast, p_fast.data()));
  ASSERT_TRUE(exact.Evaluate(blocks.data(), &r_exact, p_exact.data()));
  EXPECT_NEAR(r_fast, r_exact, 1e-5 * r_exact);
  for (size_t b = 0; b < sizes.size(); ++b) {
    double scale = 0, worst = 0;
    for (int32_t k = 0; k < sizes[b]; ++k) {
      scale = std::max(scale, std::abs(j_exact[b][k]));
      worst = std::max(worst, std::abs(j_fast[b][k] - j_exact[b][k]));
    }
    EXPECT_LT(worst, 1e-3 * scale) << "block " << b;
  }
  EXPECT_GT(fast.last_psnr(), 0);
  EXPECT_EQ(fast.last_mean2d_gradient().size(), static_cast<size_t>(s.count));
}

TEST(PhotometricCost, RejectsBadSetups) {
  const SmallScene s(4);
  EXPECT_ANY_THROW(PhotometricCost(s.count, 4, s.camera, s.target, {}));
  EXPECT_ANY_THROW(PhotometricCost(s.count, 1, s.camera, std::vector<float>(10), {}));
  PhotometricCost cost(s.count, 1, s.camera, s.target, {});
  EXPECT_ANY_THROW(cost.set_active_sh_degree(2));
  cost.set_active_sh_degree(0);
}

}  // namespace
}  // namespace sg
