#include "core/eval/feature_grouping.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/expect_error.h"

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

TEST(AdjustedRandIndex, HandComputedFromTheContingencyTable) {
  // a = {0,0,0,1,1,1}, b = {0,0,1,1,2,2}: cells (a0,b0) 2, (a0,b1) 1, (a1,b1) 1, (a1,b2) 2.
  // Pairs within cells: 1 + 0 + 0 + 1 = 2; within rows of a: 3 + 3 = 6; within columns of b:
  // 1 + 1 + 1 = 3; all pairs C(6,2) = 15. Expected 6 * 3 / 15 = 1.2, maximum (6 + 3) / 2 = 4.5:
  // ARI = (2 - 1.2) / (4.5 - 1.2) = 8 / 33.
  EXPECT_NEAR(AdjustedRandIndex({0, 0, 0, 1, 1, 1}, {0, 0, 1, 1, 2, 2}), 8.0 / 33.0, 1e-12);
  EXPECT_NEAR(AdjustedRandIndex({0, 0, 1, 1, 2, 2}, {0, 0, 0, 1, 1, 1}), 8.0 / 33.0, 1e-12);
  // One side a single group: cells 1 + 1 = 2, rows 6, columns 2, expected 6 * 2 / 6 = 2,
  // maximum 4: (2 - 2) / (4 - 2) = 0, no better than chance.
  EXPECT_DOUBLE_EQ(AdjustedRandIndex({0, 0, 0, 0}, {0, 0, 1, 1}), 0.0);
  EXPECT_DOUBLE_EQ(AdjustedRandIndex({3}, {4}), 1.0);
  testing::ExpectError(
      [] {
        AdjustedRandIndex({0, 1}, {0});
      },
      "AdjustedRandIndex", "differ in length");
}

// Unit 2-d features at the given angles (degrees), scaled by `scale` (grouping normalises).
std::vector<float> AtAngles(const std::vector<double>& degrees, float scale) {
  const int n = static_cast<int>(degrees.size());
  std::vector<float> f(2 * size_t(n));
  for (int p = 0; p < n; ++p) {
    f[p] = scale * static_cast<float>(std::cos(degrees[p] * M_PI / 180));
    f[n + p] = scale * static_cast<float>(std::sin(degrees[p] * M_PI / 180));
  }
  return f;
}

TEST(GroupByCosine, LeadersThatStillMatchAreMerged) {
  // Threshold 0.8 (36.9 degrees), pixels at 0, 50, 24, 40 degrees. Leaders: 0 starts group A;
  // 50 (cos 50 = 0.64) starts B; 24 joins A (cos 24 = 0.91 > cos 26 = 0.90 to B), A's mean at
  // 12; 40 joins B (cos 10 against cos 28), B's mean at 45. The means are 33 degrees apart,
  // cos 33 = 0.84 > 0.8: merged, everything is one group.
  const std::vector<float> f = AtAngles({0, 50, 24, 40}, 3.0f);
  EXPECT_EQ(GroupByCosine(f.data(), 2, 4, {0, 1, 2, 3}, 0.8), (std::vector<int>{0, 0, 0, 0}));
  // At 0.85 (31.8 degrees) the two leaders stay apart.
  EXPECT_EQ(GroupByCosine(f.data(), 2, 4, {0, 1, 2, 3}, 0.85), (std::vector<int>{0, 1, 0, 1}));
}

TEST(GroupByCosine, LastPassMovesAPixelToTheMeanItMatchesBest) {
  // Threshold 0.9 (25.8 degrees), pixels at 0, 0, 0, 24, 50, 32 degrees. 24 joins the three at
  // 0 (cos 24 = 0.914), pulling their mean only to 5.9 degrees; 50 starts a group that 32 joins
  // (mean 41). The means are 35 degrees apart (no merge). In the last pass 24 is 18.1 degrees
  // from the first mean and 17 from the second: it moves to the second.
  const std::vector<float> f = AtAngles({0, 0, 0, 24, 50, 32, 90}, 1.0f);
  // Pixel 6 (at 90 degrees) is not listed and must not matter.
  EXPECT_EQ(GroupByCosine(f.data(), 2, 7, {0, 1, 2, 3, 4, 5}, 0.9),
            (std::vector<int>{0, 0, 0, 1, 1, 1}));
  // Listing a subset groups only those pixels, in the order given.
  EXPECT_EQ(GroupByCosine(f.data(), 2, 7, {6, 0}, 0.9), (std::vector<int>{0, 1}));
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
