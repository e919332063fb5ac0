#include "clustering/kmeans.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "clustering/normalised_features.h"

namespace sg {
namespace {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Parallel work goes over fixed blocks of points, so what each block computes (and hence the
// result) does not depend on the number of threads.
constexpr Eigen::Index kBlockRows = 256;

template <typename Fn>
void ForEachBlock(Eigen::Index n, const Fn& fn) {
  const Eigen::Index blocks = (n + kBlockRows - 1) / kBlockRows;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index begin = b * kBlockRows;
    fn(begin, std::min(n, begin + kBlockRows));
  });
}

// A uniform double in [0, 1) from the top 53 bits, the same with every standard library.
double Uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// k-means++ (Arthur and Vassilvitskii 2007): the first centre is a uniform pick, each next one is
// drawn with probability proportional to the squared distance to the nearest centre so far. Stops
// early when every point coincides with a centre (fewer than k distinct points).
RowMatrixXf SeedCentres(const RowMatrixXf& points, int k, std::mt19937_64& rng) {
  const Eigen::Index n = points.rows();
  std::vector<Eigen::Index> chosen{std::min(n - 1, static_cast<Eigen::Index>(Uniform01(rng) * n))};
  Eigen::VectorXd nearest = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  while (static_cast<int>(chosen.size()) < k) {
    const auto centre = points.row(chosen.back());
    ForEachBlock(n, [&](Eigen::Index begin, Eigen::Index end) {
      for (Eigen::Index i = begin; i < end; ++i)
        nearest[i] = std::min<double>(nearest[i], (points.row(i) - centre).squaredNorm());
    });
    const double total = nearest.sum();
    if (!(total > 0)) break;
    // The first point where the running sum passes the draw; rounding can leave the draw unspent,
    // then the last point with weight takes it.
    double draw = Uniform01(rng) * total;
    Eigen::Index pick = -1;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (nearest[i] <= 0) continue;
      pick = i;
      draw -= nearest[i];
      if (draw < 0) break;
    }
    chosen.push_back(pick);
  }
  RowMatrixXf centres(static_cast<Eigen::Index>(chosen.size()), points.cols());
  for (size_t j = 0; j < chosen.size(); ++j)
    centres.row(static_cast<Eigen::Index>(j)) = points.row(chosen[j]);
  return centres;
}

// Each point's nearest centre (ties to the lower index) and squared distance to it, from
// ||p||^2 - 2 p.c + ||c||^2 with one matrix product per block.
void AssignToNearest(const RowMatrixXf& points, const Eigen::VectorXf& point_norms,
                     const RowMatrixXf& centres, std::vector<int>* assignment,
                     Eigen::VectorXf* distance) {
  const Eigen::VectorXf centre_norms = centres.rowwise().squaredNorm();
  const Eigen::Index k = centres.rows();
  assignment->resize(static_cast<size_t>(points.rows()));
  distance->resize(points.rows());
  ForEachBlock(points.rows(), [&](Eigen::Index begin, Eigen::Index end) {
    // k x block, column-major: one contiguous column of centre products per point.
    const Eigen::MatrixXf products = centres * points.middleRows(begin, end - begin).transpose();
    for (Eigen::Index i = begin; i < end; ++i) {
      const float* column = products.col(i - begin).data();
      Eigen::Index best = 0;
      float best_value = std::numeric_limits<float>::infinity();
      for (Eigen::Index j = 0; j < k; ++j) {
        const float value = centre_norms[j] - 2 * column[j];
        if (value < best_value) best_value = value, best = j;
      }
      (*assignment)[static_cast<size_t>(i)] = static_cast<int>(best);
      (*distance)[i] = std::max(0.0f, point_norms[i] + best_value);
    }
  });
}

// Moves the points farthest from their centres into the empty clusters, taking only points whose
// cluster keeps another member and that do not sit on their centre.
void ReseedEmptyClusters(const Eigen::VectorXf& distance, int k, std::vector<int>* assignment) {
  std::vector<int> count(static_cast<size_t>(k), 0);
  for (const int a : *assignment) ++count[static_cast<size_t>(a)];
  if (std::find(count.begin(), count.end(), 0) == count.end()) return;
  std::vector<Eigen::Index> by_distance(assignment->size());
  std::iota(by_distance.begin(), by_distance.end(), Eigen::Index{0});
  std::stable_sort(by_distance.begin(), by_distance.end(),
                   [&](Eigen::Index a, Eigen::Index b) { return distance[a] > distance[b]; });
  size_t next = 0;
  for (int j = 0; j < k; ++j) {
    if (count[static_cast<size_t>(j)] > 0) continue;
    while (next < by_distance.size() &&
           count[static_cast<size_t>((*assignment)[static_cast<size_t>(by_distance[next])])] < 2)
      ++next;
    if (next == by_distance.size() || distance[by_distance[next]] <= 0) return;
    int& a = (*assignment)[static_cast<size_t>(by_distance[next++])];
    --count[static_cast<size_t>(a)];
    a = j;
    count[static_cast<size_t>(j)] = 1;
  }
}

// Each non-empty cluster's centre becomes the mean of its points, summed serially (in double) so
// the sums do not depend on the threads.
void UpdateCentres(const RowMatrixXf& points, const std::vector<int>& assignment,
                   RowMatrixXf* centres) {
  RowMatrixXd sums = RowMatrixXd::Zero(centres->rows(), centres->cols());
  std::vector<int> count(static_cast<size_t>(centres->rows()), 0);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const int a = assignment[static_cast<size_t>(i)];
    sums.row(a) += points.row(i).cast<double>();
    ++count[static_cast<size_t>(a)];
  }
  for (Eigen::Index j = 0; j < centres->rows(); ++j)
    if (count[static_cast<size_t>(j)] > 0)
      centres->row(j) = (sums.row(j) / count[static_cast<size_t>(j)]).cast<float>();
}

}  // namespace

KMeansClustering::KMeansClustering(std::uint64_t seed, int max_iterations)
    : seed_(seed), max_iterations_(max_iterations) {}

SuperGAssignment KMeansClustering::Cluster(const AnchorFeatures& anchors, int target_superg) {
  CheckClusteringInput(anchors, target_superg, "kmeans");
  const RowMatrixXf points = NormalisedFeatures(anchors, /*with_positions=*/true);
  const Eigen::VectorXf point_norms = points.rowwise().squaredNorm();
  std::mt19937_64 rng(seed_);
  RowMatrixXf centres = SeedCentres(points, std::min(target_superg, anchors.size()), rng);
  const int k = static_cast<int>(centres.rows());

  std::vector<int> assignment, previous;
  Eigen::VectorXf distance;
  AssignToNearest(points, point_norms, centres, &assignment, &distance);
  for (int iteration = 0; iteration < max_iterations_; ++iteration) {
    ReseedEmptyClusters(distance, k, &assignment);
    UpdateCentres(points, assignment, &centres);
    previous.swap(assignment);
    AssignToNearest(points, point_norms, centres, &assignment, &distance);
    if (assignment == previous) break;
  }
  return CompactAssignment(assignment);
}

}  // namespace sg
