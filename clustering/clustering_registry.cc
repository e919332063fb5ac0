#include "clustering/clustering_method.h"
#include "clustering/kmeans.h"
#include "clustering/per_anchor.h"
#include "clustering/vccs.h"

namespace sg {
namespace {

ClusteringRegistry MakeClusteringRegistry() {
  ClusteringRegistry r("clustering method");
  r.AddPlanned("learned", "SPNet-style clustering network over k nearest SuperGs (paper eq. 4)",
               "stage-2");
  r.Add("kmeans", "k-means++ on normalised {x, f^g, f^s} with k = S (Table 4 e)",
        [] { return std::make_unique<KMeansClustering>(/*seed=*/0); });
  r.Add("vccs", "PCL SupervoxelClustering on anchors, PCA of the features as normals",
        [] { return std::make_unique<VccsClustering>(); });
  r.Add("per_anchor", "every anchor is its own SuperG (Table 4 a)",
        [] { return std::make_unique<PerAnchorClustering>(); });
  return r;
}

}  // namespace

const ClusteringRegistry& ClusteringMethods() {
  static const ClusteringRegistry registry = MakeClusteringRegistry();
  return registry;
}

}  // namespace sg
