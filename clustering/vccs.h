// The VCCS ablation: PCL's pcl::SupervoxelClustering (Papon et al. 2013) on the anchors mapped to a
// point cloud, "using the concatenated features as normals". Points are the anchor positions x; the
// normalised [f^g | f^s] (clustering/normalised_features.h) is reduced by PCA to 3 components,
// which go, scaled to unit length, into the normal channel, and, since VCCS compares normals up to
// sign, also into the colour channel (each component at 128 + 64 * value / its standard deviation,
// clamped to 0..255). The seed resolution is searched (bisection in log scale, at most 12 runs) for
// the supervoxel count closest to S; the voxel resolution is half the seed resolution but at least
// the median anchor spacing, so neighbouring anchors fall in adjacent voxels.
#pragma once

#include "clustering/clustering_method.h"

namespace sg {

class VccsClustering : public ClusteringMethod {
 public:
  // Anchors that VCCS leaves outside every supervoxel join the supervoxel of their nearest labelled
  // anchor; if VCCS labels none (or all anchors coincide), all anchors form one SuperG.
  SuperGAssignment Cluster(const AnchorFeatures& anchors, int target_superg) override;
};

}  // namespace sg
