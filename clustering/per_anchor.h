// The "no SuperG" ablation (Table 4 a): every anchor is its own SuperG.
#pragma once

#include "clustering/clustering_method.h"

namespace sg {

class PerAnchorClustering : public ClusteringMethod {
 public:
  SuperGAssignment Cluster(const AnchorFeatures& anchors, int target_superg) override;
};

}  // namespace sg
