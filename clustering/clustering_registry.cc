#include "clustering/clustering_method.h"
#include "clustering/kmeans.h"
#include "clustering/learned_clustering.h"
#include "clustering/per_anchor.h"
#include "clustering/vccs.h"
#include "core/config/config.h"

namespace sg {
namespace {

ClusteringRegistry MakeClusteringRegistry() {
  ClusteringRegistry r("clustering method");
  r.Add("learned",
        "the paper's clustering network over the k nearest SuperGs (eq. 4), trained on L_recon + "
        "L_compact",
        [](const Config& c) { return std::make_unique<LearnedClustering>(c); });
  r.Add("kmeans", "k-means++ on normalised {x, f^g, f^s} with k = S (Table 4 e)",
        [](const Config& c) {
          return std::make_unique<KMeansClustering>(static_cast<uint64_t>(c.GetInt("stage2.seed")));
        });
  r.Add("vccs", "PCL SupervoxelClustering on anchors, PCA of the features as normals",
        [](const Config&) { return std::make_unique<VccsClustering>(); });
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
