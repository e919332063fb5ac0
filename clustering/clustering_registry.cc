#include "clustering/clustering_method.h"
#include "clustering/per_anchor.h"

namespace sg {
namespace {

ClusteringRegistry MakeClusteringRegistry() {
  ClusteringRegistry r("clustering method");
  r.AddPlanned("learned", "SPNet-style clustering network over k nearest SuperGs (paper eq. 4)",
               "stage-2");
  r.AddPlanned("kmeans", "k-means++ on normalised {x, f^g, f^s} with k = S", "stage-2");
  r.AddPlanned("vccs", "PCL SupervoxelClustering on anchors with packed features", "stage-2");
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
