#include "clustering/clustering_network.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "clustering/clustering_cost.h"
#include "core/model/mlp.h"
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

// A network with torch's initialisation drawn from `seed`, and its blocks in TensorNames order.
struct RandomNetwork {
  ClusteringNetwork network;
  ParameterStore store;
  std::vector<const double*> blocks;
  RandomNetwork(const ClusteringNetworkOptions& options, int geometry_dim, int segmentation_dim,
                unsigned seed)
      : network(options, geometry_dim, segmentation_dim) {
    std::mt19937_64 rng(seed);
    network.AddTensors(&store, rng);
    for (const std::string& name : network.TensorNames()) blocks.push_back(store.Get(name).data);
  }
};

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
  o.hidden = 16;  // the kernels' fixed-width loops
  ExpectGradientsMatch(o, 3, 2);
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

// The objective's terms as the paper writes the network, one candidate row at a time with the
// plain MLPs: what the batched evaluation must reproduce.
ClusteringCost::Terms ReferenceTerms(const ClusteringData& d, const ClusteringNetwork& net,
                                     const std::vector<int>& batch,
                                     const std::vector<const double*>& params) {
  const int k = d.k, h = net.options().hidden, B = static_cast<int>(batch.size());
  const RowMatrix<double>* data[3] = {&d.x, &d.s, &d.g};  // encoder order: phi, varphi, psi
  RowMatrix<double> centres[3] = {d.x0, d.s0, d.g0};
  MlpWeights<double> encoders[3];
  int block = 0, concat = 0;
  for (int e = 0; e < 3; ++e) {
    const auto encoder = ClusteringNetwork::Encoder(e);
    if (net.enabled(encoder)) {
      encoders[e] = MlpWeights<double>({net.dim(encoder), h, h}, params.data() + block);
      block += 4;
    }
    concat += net.enabled(encoder) ? h : net.dim(encoder);
  }
  const MlpWeights<double> f_sg({concat, h, 1}, params.data() + block);
  std::vector<double> A(size_t(B) * k);
  for (int t = 0;; ++t) {
    for (int b = 0; b < B; ++b) {
      for (int m = 0; m < k; ++m) {
        const int i = batch[b], j = d.candidates[size_t(i) * k + m];
        RowMatrix<double> row(1, concat);
        for (int e = 0, at = 0; e < 3; ++e) {
          const RowMatrix<double> diff = data[e]->row(i) - centres[e].row(j);
          if (net.enabled(ClusteringNetwork::Encoder(e))) {
            RowMatrix<double> y, hidden;
            encoders[e].Forward(diff, &y, &hidden);
            row.middleCols(at, h) = y;
            at += h;
          } else {
            row.middleCols(at, diff.cols()) = diff;
            at += static_cast<int>(diff.cols());
          }
        }
        RowMatrix<double> logit, hidden;
        f_sg.Forward(row, &logit, &hidden);
        A[b * k + m] = logit(0, 0);
      }
      const double top = *std::max_element(&A[b * k], &A[b * k] + k);
      double sum = 0;
      for (int m = 0; m < k; ++m) sum += (A[b * k + m] = std::exp(A[b * k + m] - top));
      for (int m = 0; m < k; ++m) A[b * k + m] /= sum;
    }
    if (t == net.options().unrolled) break;
    for (int e = 0; e < 3; ++e) {
      RowMatrix<double> sums = RowMatrix<double>::Zero(d.superg(), data[e]->cols());
      std::vector<double> weight(d.superg(), 0);
      for (int b = 0; b < B; ++b)
        for (int m = 0; m < k; ++m) {
          const int i = batch[b], j = d.candidates[size_t(i) * k + m];
          sums.row(j) += A[b * k + m] * data[e]->row(i);
          weight[j] += A[b * k + m];
        }
      for (int j = 0; j < d.superg(); ++j)
        if (weight[j] > 0) centres[e].row(j) = sums.row(j) / weight[j];
    }
  }
  auto norm = [](const auto& r) { return std::sqrt(r.squaredNorm() + 1e-12); };
  ClusteringCost::Terms terms;
  double* recon[3] = {&terms.recon_x, &terms.recon_segmentation, &terms.recon_geometry};
  for (int b = 0; b < B; ++b) {
    const int i = batch[b];
    for (int e = 0; e < 3; ++e) {
      RowMatrix<double> r = data[e]->row(i);
      for (int m = 0; m < k; ++m)
        r -= A[b * k + m] * centres[e].row(d.candidates[size_t(i) * k + m]);
      *recon[e] += norm(r) / B;
    }
    for (int m = 0; m < k; ++m)
      terms.compact +=
          A[b * k + m] * norm(d.x.row(i) - centres[0].row(d.candidates[size_t(i) * k + m])) / B;
  }
  return terms;
}

TEST(ClusteringNetwork, ObjectiveMatchesTheRowByRowNetwork) {
  const AnchorFeatures anchors = Blobs(40, 5, 4, 7);
  for (int variant = 0; variant < 3; ++variant) {
    ClusteringNetworkOptions o;
    o.k = 3;
    o.unrolled = 3;
    o.hidden = 6;
    o.use_f_varphi = variant != 1;             // a switched-off encoder between two on
    o.use_f_phi = o.use_f_psi = variant != 2;  // only F_varphi
    const ClusteringData data = PrepareClusteringData(anchors, 8, o.k);
    const ClusteringNetwork network(o, 5, 4);
    ParameterStore store;
    std::mt19937_64 rng(11 + variant);
    network.AddTensors(&store, rng);
    std::vector<const double*> params;
    for (const std::string& name : network.TensorNames()) params.push_back(store.Get(name).data);
    std::vector<int> batch;
    for (int i = data.anchors() - 1; i >= 0; i -= 3) batch.push_back(i);
    const ClusteringCost::Terms want = ReferenceTerms(data, network, batch, params);
    for (const bool double_precision : {true, false}) {
      const ClusteringCost cost(data, network, batch, ClusteringLossWeights(), double_precision);
      double residual;
      ASSERT_TRUE(cost.Evaluate(params.data(), &residual, nullptr));
      const ClusteringCost::Terms got = cost.last();
      const double tolerance = double_precision ? 1e-12 : 1e-5;
      EXPECT_NEAR(got.recon_x, want.recon_x, tolerance * want.recon_x) << variant;
      EXPECT_NEAR(got.recon_geometry, want.recon_geometry, tolerance * want.recon_geometry);
      EXPECT_NEAR(got.recon_segmentation, want.recon_segmentation,
                  tolerance * want.recon_segmentation);
      EXPECT_NEAR(got.compact, want.compact, tolerance * want.compact);
    }
  }
}

// The residual and every Jacobian entry of one evaluation.
std::vector<double> EvaluateAll(const ClusteringCost& cost, const ClusteringNetwork& network,
                                const std::vector<const double*>& params) {
  std::vector<std::vector<double>> jacobians;
  for (const int32_t size : network.BlockSizes()) jacobians.emplace_back(size_t(size));
  std::vector<double*> pointers;
  for (std::vector<double>& j : jacobians) pointers.push_back(j.data());
  std::vector<double> all(1);
  EXPECT_TRUE(cost.Evaluate(params.data(), all.data(), pointers.data()));
  for (const std::vector<double>& j : jacobians) all.insert(all.end(), j.begin(), j.end());
  return all;
}

TEST(ClusteringNetwork, ThreadsDoNotChangeTheEvaluation) {
  // Enough anchors for several anchor groups and chunks, a full-width hidden layer.
  const AnchorFeatures anchors = Blobs(1100, 8, 5, 13);
  ClusteringNetworkOptions o;
  o.unrolled = 2;
  const ClusteringData data = PrepareClusteringData(anchors, 60, o.k);
  const RandomNetwork random(o, 8, 5, 3);
  const ClusteringNetwork& network = random.network;
  const std::vector<const double*>& params = random.blocks;
  std::vector<int> batch(data.anchors());
  for (int i = 0; i < data.anchors(); ++i) batch[i] = i;
  std::shuffle(batch.begin(), batch.end(), std::mt19937(5));
  for (const bool double_precision : {false, true}) {
    const ClusteringCost cost(data, network, batch, ClusteringLossWeights(), double_precision);
    const std::vector<double> threaded = EvaluateAll(cost, network, params);
    std::vector<double> serial;
    {
      const tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
      serial = EvaluateAll(cost, network, params);
    }
    EXPECT_EQ(threaded, serial) << "double precision " << double_precision;
    if (double_precision) continue;
    // And float stays close to double.
    const ClusteringCost exact(data, network, batch, ClusteringLossWeights(), true);
    const std::vector<double> want = EvaluateAll(exact, network, params);
    double error = 0, size = 0;
    for (size_t e = 1; e < want.size(); ++e) {
      error += (threaded[e] - want[e]) * (threaded[e] - want[e]);
      size += want[e] * want[e];
    }
    EXPECT_NEAR(threaded[0], want[0], 1e-5 * want[0]);
    EXPECT_LT(std::sqrt(error / size), 1e-4);
  }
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

// The hard assignment's association is A^(T) over the candidates, in the compacted SuperG ids:
// rows sum to 1 and their strongest candidate is the assignment.
TEST(ClusteringNetwork, AssignKeepsTheSoftAssociation) {
  const AnchorFeatures anchors = Blobs(20, 4, 3, 6);
  const ClusteringNetworkOptions options;
  const ClusteringData data = PrepareClusteringData(anchors, 12, options.k);
  const RandomNetwork random(options, 4, 3, 2);
  const SuperGAssignment a = random.network.Assign(data, random.blocks.data());
  ASSERT_EQ(a.association.k, options.k);
  ASSERT_EQ(a.association.anchors(), data.anchors());
  a.association.Check(data.anchors(), a.num_superg, "association");
  EXPECT_EQ(a.association.Strongest(), a.superg_of_anchor);
  // Soft: most anchors share their weight among several SuperGs.
  int shared = 0;
  for (int i = 0; i < data.anchors(); ++i) {
    int used = 0;
    for (int c = 0; c < options.k; ++c) used += a.association.weight[i * options.k + c] > 0.01f;
    shared += used > 1;
  }
  EXPECT_GT(shared, data.anchors() / 2);
}

TEST(FarthestPointSample, EqualsOneSerialScanWithAnyThreads) {
  // 10000 points in a coarse grid (many equal distances, so ties decide) over several blocks.
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> cell(0, 9);
  RowMatrix<double> points(10000, 3);
  for (Eigen::Index k = 0; k < points.size(); ++k) points.data()[k] = cell(rng);
  std::vector<int> serial;
  std::vector<double> distance(points.rows(), std::numeric_limits<double>::infinity());
  for (int c = 0, next = 0; c < 60; ++c) {
    serial.push_back(next);
    int far = 0;
    for (int i = 0; i < points.rows(); ++i) {
      distance[i] = std::min(distance[i], (points.row(i) - points.row(next)).squaredNorm());
      if (distance[i] > distance[far]) far = i;
    }
    next = far;
  }
  for (const int threads : {1, 2}) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    EXPECT_EQ(FarthestPointSample(points, 60), serial) << threads;
  }
}

}  // namespace
}  // namespace sg
