#include "clustering/normalised_features.h"

#include <gtest/gtest.h>

#include "tests/clustering/blobs.h"

namespace sg {
namespace {

TEST(NormaliseBlock, CentredUnitRmsRowsAndScaleInvariant) {
  const AnchorFeatures a = sg::testing::RandomAnchors(200, 5, 0);
  const RowMatrixXf n = NormaliseBlock(a.geometry);
  EXPECT_LT(n.colwise().mean().norm(), 1e-5f);
  EXPECT_NEAR(n.rowwise().squaredNorm().mean(), 1.0f, 1e-5f);
  const RowMatrixXf shifted_scaled = (1000.0f * a.geometry).array() + 3.0f;
  EXPECT_LT((NormaliseBlock(shifted_scaled) - n).cwiseAbs().maxCoeff(), 1e-3f);
  EXPECT_TRUE(NormaliseBlock(RowMatrixXf::Constant(4, 2, 5.0f)).isZero());
}

TEST(NormalisedFeatures, ConcatenatesTheNonEmptyBlocks) {
  const AnchorFeatures a = sg::testing::RandomAnchors(50, 4, 0);
  EXPECT_EQ(NormalisedFeatures(a, true).cols(), 7);
  EXPECT_EQ(NormalisedFeatures(a, false).cols(), 4);
  // Each block weighs the same: mean squared row norm 1 per block.
  EXPECT_NEAR(NormalisedFeatures(a, true).rowwise().squaredNorm().mean(), 2.0f, 1e-4f);
}

}  // namespace
}  // namespace sg
