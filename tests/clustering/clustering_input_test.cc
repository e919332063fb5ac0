// What every built clustering method of the registry shares: input checks, clamping to N,
// features without a segmentation block, and assignments that cover every anchor.
#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "clustering/clustering_method.h"
#include "core/config/config.h"
#include "tests/clustering/blobs.h"
#include "tests/expect_error.h"

namespace sg {
namespace {

using sg::testing::ExpectError;
using sg::testing::RandomAnchors;

void ExpectValid(const SuperGAssignment& a, int n) {
  ASSERT_EQ(a.superg_of_anchor.size(), static_cast<size_t>(n));
  ASSERT_GE(a.num_superg, 1);
  std::vector<bool> used(static_cast<size_t>(a.num_superg), false);
  for (const int s : a.superg_of_anchor) {
    ASSERT_TRUE(s >= 0 && s < a.num_superg) << s;
    used[static_cast<size_t>(s)] = true;
  }
  for (size_t s = 0; s < used.size(); ++s) EXPECT_TRUE(used[s]) << "SuperG " << s << " is empty";
}

class BuiltClustering : public ::testing::TestWithParam<const char*> {
 protected:
  std::unique_ptr<ClusteringMethod> Make() const {
    Config config;
    config.Set("stage2.iterations", "5", "test");  // the learned plugin trains briefly
    return ClusteringMethods().Require(GetParam(), "test")(config);
  }
};

TEST_P(BuiltClustering, ClampsTheTargetToTheNumberOfAnchors) {
  const AnchorFeatures anchors = RandomAnchors(12, 4, 4);
  const SuperGAssignment a = Make()->Cluster(anchors, 1000);
  ExpectValid(a, 12);
  EXPECT_LE(a.num_superg, 12);
}

TEST_P(BuiltClustering, WorksWithoutSegmentationFeatures) {
  AnchorFeatures anchors = RandomAnchors(500, 8, 0);
  ExpectValid(Make()->Cluster(anchors, 20), 500);
  anchors.segmentation.resize(0, 0);  // an empty block need not have rows
  ExpectValid(Make()->Cluster(anchors, 20), 500);
}

TEST_P(BuiltClustering, SingleAnchor) {
  const SuperGAssignment a = Make()->Cluster(RandomAnchors(1, 4, 4), 5);
  EXPECT_EQ(a.num_superg, 1);
  EXPECT_EQ(a.superg_of_anchor, std::vector<int>{0});
}

TEST_P(BuiltClustering, RejectsBadInput) {
  const std::string where = std::string("clustering '") + GetParam() + "'";
  ExpectError([&] { Make()->Cluster(AnchorFeatures{}, 10); }, where, "no anchors to cluster");
  ExpectError([&] { Make()->Cluster(RandomAnchors(10, 4, 4), 0); }, where, "must be >= 1, got 0");
  AnchorFeatures short_geometry = RandomAnchors(10, 4, 4);
  short_geometry.geometry.conservativeResize(9, 4);
  ExpectError([&] { Make()->Cluster(short_geometry, 3); }, where,
              "geometry features has 9 rows, expected one per anchor (10)");
  AnchorFeatures nan = RandomAnchors(10, 4, 4);
  nan.segmentation(3, 1) = std::numeric_limits<float>::quiet_NaN();
  ExpectError([&] { Make()->Cluster(nan, 3); }, where,
              "segmentation features has NaN or infinite values");
}

INSTANTIATE_TEST_SUITE_P(Clustering, BuiltClustering,
                         ::testing::Values("learned", "kmeans", "vccs"));

TEST(ClusteringRegistry, HoldsEveryMethodAndSuggestsTheNearestForATypo) {
  for (const char* name : {"learned", "kmeans", "vccs", "per_anchor"})
    EXPECT_TRUE(ClusteringMethods().Contains(name)) << name;
  ExpectError([] { ClusteringMethods().Get("kmean", "stage2.clustering"); }, "stage2.clustering",
              "did you mean 'kmeans'?");
}

TEST(CompactAssignment, RenumbersInOrderOfFirstAppearance) {
  const SuperGAssignment a = CompactAssignment({7, 3, 7, -1, 3});
  EXPECT_EQ(a.num_superg, 3);
  EXPECT_EQ(a.superg_of_anchor, (std::vector<int>{0, 1, 0, 2, 1}));
}

}  // namespace
}  // namespace sg
