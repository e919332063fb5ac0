#include "clustering/kmeans.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "clustering/purity.h"
#include "tests/clustering/blobs.h"

namespace sg {
namespace {

using sg::testing::MakeBlobs;

TEST(KMeansClustering, RecoversSeparatedBlobs) {
  const auto blobs = MakeBlobs(5, 200, 8, 16, 0.05f);
  const SuperGAssignment a = KMeansClustering(0).Cluster(blobs.anchors, 5);
  ASSERT_EQ(a.superg_of_anchor.size(), blobs.blob_of_anchor.size());
  EXPECT_EQ(a.num_superg, 5);
  EXPECT_DOUBLE_EQ(SuperGPurity(a, blobs.blob_of_anchor), 1.0);
}

TEST(KMeansClustering, ManySuperGsAreNonEmptyAndPure) {
  const auto blobs = MakeBlobs(5, 200, 8, 16, 0.05f);
  const SuperGAssignment a = KMeansClustering(0).Cluster(blobs.anchors, 50);
  EXPECT_EQ(a.num_superg, 50);
  std::vector<int> size(static_cast<size_t>(a.num_superg), 0);
  for (const int s : a.superg_of_anchor) ++size[static_cast<size_t>(s)];
  for (const int s : size) EXPECT_GT(s, 0);
  EXPECT_DOUBLE_EQ(SuperGPurity(a, blobs.blob_of_anchor), 1.0);
}

TEST(KMeansClustering, SameResultWithOneOrTwoThreads) {
  const AnchorFeatures anchors = sg::testing::RandomAnchors(3000, 8, 8);
  auto run = [&](int threads) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    return KMeansClustering(7).Cluster(anchors, 60).superg_of_anchor;
  };
  EXPECT_EQ(run(1), run(2));
  // Another seed gives another (equally valid) clustering.
  EXPECT_NE(run(2), KMeansClustering(8).Cluster(anchors, 60).superg_of_anchor);
}

TEST(KMeansClustering, DuplicatePointsYieldOnlyDistinctClusters) {
  // Four distinct points, each repeated: at most four non-empty SuperGs, whatever k.
  AnchorFeatures anchors = MakeBlobs(4, 10, 2, 0, 0.0f).anchors;
  anchors.geometry.setZero();
  const SuperGAssignment a = KMeansClustering(0).Cluster(anchors, 10);
  EXPECT_EQ(a.num_superg, 4);
}

}  // namespace
}  // namespace sg
