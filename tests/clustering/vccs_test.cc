#include "clustering/vccs.h"

#include <gtest/gtest.h>

#include "clustering/purity.h"
#include "tests/clustering/blobs.h"

namespace sg {
namespace {

TEST(VccsClustering, PureSupervoxelsNearTheTargetCount) {
  const auto blobs = sg::testing::MakeBlobs(5, 400, 8, 16, 0.05f);
  const SuperGAssignment a = VccsClustering().Cluster(blobs.anchors, 40);
  ASSERT_EQ(a.superg_of_anchor.size(), blobs.blob_of_anchor.size());
  for (const int s : a.superg_of_anchor) ASSERT_TRUE(s >= 0 && s < a.num_superg) << s;
  EXPECT_NEAR(a.num_superg, 40, 12);
  EXPECT_DOUBLE_EQ(SuperGPurity(a, blobs.blob_of_anchor), 1.0);
}

TEST(VccsClustering, AllAnchorsCoincidingFormOneSuperG) {
  AnchorFeatures anchors = sg::testing::RandomAnchors(5, 4, 4);
  anchors.positions.setConstant(0.5f);
  const SuperGAssignment a = VccsClustering().Cluster(anchors, 3);
  EXPECT_EQ(a.num_superg, 1);
  EXPECT_EQ(a.superg_of_anchor, std::vector<int>(5, 0));
}

}  // namespace
}  // namespace sg
