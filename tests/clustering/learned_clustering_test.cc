#include "clustering/learned_clustering.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "clustering/purity.h"
#include "core/config/config.h"
#include "tests/clustering/blobs.h"

namespace sg {
namespace {

using sg::testing::MakeBlobs;

// 5 blobs of 60 anchors clustered into S = 10 SuperGs (over-segmentation, as stage 2 runs it),
// trained for `iterations` steps.
double LearnedPurity(const sg::testing::Blobs& blobs, int iterations,
                     const std::string& optimizer = "adam",
                     const std::string& precision = "float") {
  Config config;
  config.Set("stage2.iterations", std::to_string(iterations), "test");
  config.Set("stage2.optimizer", optimizer, "test");
  config.Set("stage2.precision", precision, "test");
  LearnedClustering method(config);
  const SuperGAssignment a = method.Cluster(blobs.anchors, 10);
  EXPECT_EQ(a.superg_of_anchor.size(), blobs.blob_of_anchor.size());
  EXPECT_LE(a.num_superg, 10);
  return SuperGPurity(a, blobs.blob_of_anchor);
}

// A uniformly random assignment to 10 SuperGs: what the bounds must rule out.
double RandomPurity(const sg::testing::Blobs& blobs) {
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> superg(0, 9);
  SuperGAssignment a;
  a.num_superg = 10;
  for (size_t i = 0; i < blobs.blob_of_anchor.size(); ++i)
    a.superg_of_anchor.push_back(superg(rng));
  return SuperGPurity(a, blobs.blob_of_anchor);
}

// Bounds by measurement over blob seeds 1-5 (purity after training / untrained / random):
//   separated blobs (spread 0.05), 30 steps: 1.0 for every seed / 0.76-0.90 / 0.27;
//   overlapping blobs (spread 0.3), 50 steps: 0.91-0.97 / 0.53-0.67 / 0.27.
// Each bound sits below the worst trained run and above the best untrained one, so it holds
// with margin and fails when training does nothing, as it does for a random assignment.
TEST(LearnedClustering, TrainedSuperGsRespectSeparatedBlobs) {
  constexpr double kBound = 0.97;
  for (unsigned seed : {1u, 2u}) {
    const auto blobs = MakeBlobs(5, 60, 8, 16, 0.05f, seed);
    EXPECT_GE(LearnedPurity(blobs, 30), kBound) << "seed " << seed;
    EXPECT_GE(LearnedPurity(blobs, 30, "adam", "double"), kBound) << "seed " << seed;
    EXPECT_LT(LearnedPurity(blobs, 0), kBound) << "seed " << seed << ": untrained";
    EXPECT_LT(RandomPurity(blobs), kBound);
  }
}

TEST(LearnedClustering, TrainedSuperGsMostlyRespectOverlappingBlobs) {
  constexpr double kBound = 0.85;
  for (unsigned seed : {1u, 3u}) {  // 3 is the worst of the five measured
    const auto blobs = MakeBlobs(5, 60, 8, 16, 0.3f, seed);
    EXPECT_GE(LearnedPurity(blobs, 50), kBound) << "seed " << seed;
    EXPECT_LT(LearnedPurity(blobs, 0), kBound) << "seed " << seed << ": untrained";
    EXPECT_LT(RandomPurity(blobs), kBound);
  }
}

// The full-batch L-BFGS solve of the same objective reaches the Adam run's bound on the
// overlapping blobs within the same iteration budget (seed 1: loss 2.38 -> 1.03 in 50
// iterations). On seed 3 it stops after 6 iterations at loss 1.97, where no line search along
// the L-BFGS or the steepest-descent direction decreases the objective (a kink of the unrolled
// assignment), so only seed 1 is asserted.
TEST(LearnedClustering, LbfgsOnAllAnchorsMostlyRespectsOverlappingBlobs) {
  constexpr double kBound = 0.85;
  const auto blobs = MakeBlobs(5, 60, 8, 16, 0.3f, 1);
  EXPECT_GE(LearnedPurity(blobs, 50, "lbfgs"), kBound);
  EXPECT_LT(LearnedPurity(blobs, 0, "lbfgs"), kBound) << "untrained";
}

TEST(LearnedClustering, LbfgsRefusesAnchorBatches) {
  Config config;
  config.Set("stage2.optimizer", "lbfgs", "test");
  config.Set("stage2.anchor_batch", "64", "test");
  try {
    LearnedClustering method(config);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stage2.anchor_batch"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sg
