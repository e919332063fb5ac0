#include "core/eval/feature_grouping.h"

#include <gtest/gtest.h>

#include <random>

namespace sg {
namespace {

TEST(AdjustedRandIndex, KnownValues) {
  EXPECT_DOUBLE_EQ(AdjustedRandIndex({0, 0, 1, 1}, {5, 5, 2, 2}),
                   1.0);  // same partition, other names
  EXPECT_DOUBLE_EQ(AdjustedRandIndex({0, 0, 0}, {1, 1, 1}), 1.0);
  // sklearn.metrics.adjusted_rand_score([0, 0, 1, 1], [0, 0, 1, 2]) = 0.5714285714285715
  EXPECT_NEAR(AdjustedRandIndex({0, 0, 1, 1}, {0, 0, 1, 2}), 0.5714285714285715, 1e-12);
  // adjusted_rand_score([0, 0, 1, 1], [0, 1, 0, 1]) = -0.5
  EXPECT_NEAR(AdjustedRandIndex({0, 0, 1, 1}, {0, 1, 0, 1}), -0.5, 1e-12);
}

TEST(GroupByCosine, SeparatesDirectionsAndMergesNoisyCopies) {
  // 3 groups of 50 pixels along three axes of a 4-d space, with noise well inside cosine 0.8.
  std::mt19937 rng(1);
  std::normal_distribution<float> noise(0, 0.05f);
  const int dim = 4, plane = 150;
  std::vector<float> f(size_t(dim) * plane);
  std::vector<int> pixels, truth;
  for (int p = 0; p < plane; ++p) {
    for (int c = 0; c < dim; ++c)
      f[size_t(c) * plane + p] = (c == p % 3 ? 2.0f : 0.0f) + noise(rng);
    pixels.push_back(p);
    truth.push_back(p % 3);
  }
  EXPECT_DOUBLE_EQ(AdjustedRandIndex(truth, GroupByCosine(f.data(), dim, plane, pixels, 0.8)), 1.0);
  // At a threshold no two noisy copies reach, everything is split apart.
  const std::vector<int> split = GroupByCosine(f.data(), dim, plane, pixels, 0.99999);
  EXPECT_LT(AdjustedRandIndex(truth, split), 0.5);
}

}  // namespace
}  // namespace sg
