// A SuperG clustering method: anchors (position, geometry feature f^g, segmentation feature f^s) in,
// a hard anchor -> SuperG assignment out. Every method of the stage-2 ablation has this shape.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/registry.h"

namespace sg {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct AnchorFeatures {
  RowMatrixXf positions;      // N x 3
  RowMatrixXf geometry;       // N x 32, f^g
  RowMatrixXf segmentation;   // N x 32, f^s
  int size() const { return static_cast<int>(positions.rows()); }
};

struct SuperGaussianAssignment {
  std::vector<int> superg_of_anchor;  // N entries in [0, num_superg)
  int num_superg = 0;
};

class ClusteringMethod {
 public:
  virtual ~ClusteringMethod() = default;
  // `target_superg` is S from config; a method may return fewer (or, per-anchor, N).
  virtual SuperGaussianAssignment Cluster(const AnchorFeatures& anchors, int target_superg) = 0;
};

using ClusteringFactory = std::function<std::unique_ptr<ClusteringMethod>()>;
using ClusteringRegistry = Registry<ClusteringFactory>;

// All clustering methods, registered in clustering_registry.cc.
const ClusteringRegistry& ClusteringMethods();

}  // namespace sg
