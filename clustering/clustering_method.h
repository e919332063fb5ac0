// A SuperG clustering method: anchors (position, geometry feature f^g, segmentation feature f^s)
// in, a hard anchor -> SuperG assignment out. Every method of the stage-2 ablation has this shape.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/model/anchor_association.h"
#include "core/optim/loop_checkpoints.h"
#include "core/registry.h"

namespace sg {

class Config;
class ParameterStore;

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct AnchorFeatures {
  RowMatrixXf positions;  // N x 3, x
  RowMatrixXf geometry;   // N x |f^g|
  // N x D_s, where D_s may be 0: config `stage2.features` chooses what the clustering sees
  // (coordinates and geometry only, plus instance features, plus hierarchical features, or all of
  // f^s) and the stage-2 pipeline fills the matching columns.
  RowMatrixXf segmentation;
  int size() const { return static_cast<int>(positions.rows()); }
};

struct SuperGAssignment {
  std::vector<int> superg_of_anchor;  // N entries in [0, num_superg)
  int num_superg = 0;
  // A method's soft association over the same SuperGs, whose strongest candidate is
  // superg_of_anchor; empty for the methods that only assign.
  AnchorAssociation association{0, {}, {}};
};

class ClusteringMethod {
 public:
  virtual ~ClusteringMethod() = default;
  // `target_superg` is S from config; a method may return fewer (or, per-anchor, N).
  virtual SuperGAssignment Cluster(const AnchorFeatures& anchors, int target_superg) = 0;
  // Learned state to keep in checkpoint 2 (null for methods without any).
  virtual const ParameterStore* parameters() const { return nullptr; }
  // Intermediate checkpoints of a method that trains (stage2.checkpoint_every, --resume), for the
  // next Cluster. Methods without a training loop ignore them and refuse to resume.
  virtual void SetCheckpoints(LoopCheckpoints checkpoints);
};

// Throws sg::Error naming `method` unless there is at least one anchor, target_superg >= 1, every
// matrix has one finite row per anchor (a block without columns may have no rows) and positions
// have 3 columns.
void CheckClusteringInput(const AnchorFeatures& anchors, int target_superg,
                          const std::string& method);

// Renumbers arbitrary integer labels to 0..S'-1 in order of first appearance.
SuperGAssignment CompactAssignment(const std::vector<int>& labels);

// Factories read their options from the run's config (stage2.*).
using ClusteringFactory = std::function<std::unique_ptr<ClusteringMethod>(const Config&)>;
using ClusteringRegistry = Registry<ClusteringFactory>;

// All clustering methods, registered in clustering_registry.cc.
const ClusteringRegistry& ClusteringMethods();

}  // namespace sg
