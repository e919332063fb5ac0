#include "clustering/clustering_method.h"
#include "clustering/learned_clustering.h"
#include "clustering/per_anchor.h"

namespace sg {
namespace {

ClusteringRegistry MakeClusteringRegistry() {
  ClusteringRegistry r("clustering method");
  r.Add("learned", "the paper's clustering network over the k nearest SuperGs (eq. 4), trained on L_recon + L_compact",
        [](const Config& c) { return std::make_unique<LearnedClustering>(c); });
  r.AddPlanned("kmeans", "k-means++ on normalised {x, f^g, f^s} with k = S", "stage-2");
  r.AddPlanned("vccs", "PCL SupervoxelClustering on anchors with packed features", "stage-2");
  r.Add("per_anchor", "every anchor is its own SuperG (Table 4 a)",
        [](const Config&) { return std::make_unique<PerAnchorClustering>(); });
  return r;
}

}  // namespace

const ClusteringRegistry& ClusteringMethods() {
  static const ClusteringRegistry registry = MakeClusteringRegistry();
  return registry;
}

}  // namespace sg
