#include "clustering/clustering_network.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include <random>

#include "clustering/clustering_cost.h"
#include "tests/gradient_check.h"

namespace sg {
namespace {

// Anchors in three blobs with blob-specific features.
AnchorFeatures Blobs(int per_blob, int geometry_dim, int segmentation_dim, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0, 1);
  AnchorFeatures a;
  const int N = 3 * per_blob;
  a.positions.resize(N, 3);
  a.geometry.resize(N, geometry_dim);
  a.segmentation.resize(N, segmentation_dim);
  for (int i = 0; i < N; ++i) {
    const int blob = i % 3;
    for (int c = 0; c < 3; ++c) a.positions(i, c) = (c == blob ? 2.0f : 0.0f) + 0.3f * n(rng);
    for (int c = 0; c < geometry_dim; ++c) a.geometry(i, c) = n(rng);
    for (int c = 0; c < segmentation_dim; ++c)
      a.segmentation(i, c) = (c == blob ? 1.0f : 0.0f) + 0.1f * n(rng);
  }
  return a;
}

void ExpectGradientsMatch(const ClusteringNetworkOptions& options, int segmentation_dim,
                          unsigned seed = 1) {
  const AnchorFeatures anchors = Blobs(12, 4, segmentation_dim, 3);
  const ClusteringData data = PrepareClusteringData(anchors, 6, options.k);
  const ClusteringNetwork network(options, 4, segmentation_dim);
  ParameterStore store;
  std::mt19937_64 rng(seed);
  network.AddTensors(&store, rng);
  // Larger weights than torch's initialisation make every weight matter to the associations, so
  // that no Jacobian entry sits at the finite differences' rounding level (about 1e-11).
  for (const std::string& name : network.TensorNames()) {
    const TensorView t = store.Get(name);
    for (int64_t e = 0; e < t.size(); ++e) t.data[e] *= 4.0;
  }
  std::vector<int> batch;
  for (int i = 0; i < data.anchors(); i += 2) batch.push_back(i);  // a batch, not all anchors
  ClusteringLossWeights weights;
  weights.compact = 0.7;
  weights.recon_segmentation = 1.3;
  ClusteringCost cost(data, network, batch, weights, /*double_precision=*/true);
  std::vector<const double*> blocks;
  for (const std::string& name : network.TensorNames()) blocks.push_back(store.Get(name).data);
  // Small steps: the ReLUs make the objective piecewise smooth, and Ridders' default first step
  // (1e-2 of the parameter) crosses their kinks.
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;
  testing::ExpectGradientCheckerAgrees(cost, blocks, numeric, 1e-5, 1e-9);
}

TEST(ClusteringNetwork, GradientCheckerPassesThroughTheUnrolledIterations) {
  ClusteringNetworkOptions o;
  o.k = 3;
  o.unrolled = 3;
  o.hidden = 5;
  ExpectGradientsMatch(o, 3);
}

TEST(ClusteringNetwork, GradientCheckerPassesWithoutEncodersAndSegmentation) {
  ClusteringNetworkOptions o;
  o.k = 2;
  o.unrolled = 2;
  o.hidden = 4;
  o.use_f_phi = o.use_f_varphi = o.use_f_psi = false;
  ExpectGradientsMatch(o, 3);
  o.use_f_phi = true;
  ExpectGradientsMatch(o, 0, 2);  // the appendix's "coordinates and geometry only"
}

TEST(ClusteringNetwork, InitialisationCoversTheAnchors) {
  const AnchorFeatures anchors = Blobs(20, 4, 3, 5);
  const ClusteringData d = PrepareClusteringData(anchors, 9, 3);
  EXPECT_EQ(d.superg(), 9);
  EXPECT_EQ(d.candidates.size(), size_t(60) * 3);
  // Farthest point sampling reaches every blob with the first three seeds.
  const std::vector<int> seeds = FarthestPointSample(d.x, 3);
  std::vector<int> blobs;
  for (int s : seeds) blobs.push_back(s % 3);
  std::sort(blobs.begin(), blobs.end());
  EXPECT_EQ(blobs, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(PrepareClusteringData(anchors, 500, 3).superg(), 60);  // S clamps to N
}

}  // namespace
}  // namespace sg
