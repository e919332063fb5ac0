// The K-means ablation (Table 4 e): Lloyd's algorithm with k-means++ seeding on the normalised
// concatenation {x, f^g, f^s} (clustering/normalised_features.h), k = S clamped to N.
#pragma once

#include <cstdint>

#include "clustering/clustering_method.h"

namespace sg {

class KMeansClustering : public ClusteringMethod {
 public:
  // The result depends only on the input and `seed`, not on the number of threads.
  explicit KMeansClustering(std::uint64_t seed, int max_iterations = 50);
  // Empty clusters are re-seeded at the anchors farthest from their centres; any still empty at
  // the end are dropped, so num_superg counts non-empty SuperGs.
  SuperGAssignment Cluster(const AnchorFeatures& anchors, int target_superg) override;

 private:
  std::uint64_t seed_;
  int max_iterations_;
};

}  // namespace sg
