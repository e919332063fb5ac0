#include "clustering/clustering_method.h"

#include <unordered_map>

#include "core/error.h"

namespace sg {
namespace {

void CheckBlock(const RowMatrixXf& block, const char* name, int n, const std::string& where) {
  if (block.cols() == 0) return;
  if (block.rows() != n)
    throw Error(where, std::string(name) + " has " + std::to_string(block.rows()) +
                           " rows, expected one per anchor (" + std::to_string(n) + ")");
  if (!block.allFinite()) throw Error(where, std::string(name) + " has NaN or infinite values");
}

}  // namespace

void ClusteringMethod::SetCheckpoints(LoopCheckpoints checkpoints) {
  if (checkpoints.resuming())
    throw Error("--resume", "this stage2.clustering method has no training loop to resume");
}

void CheckClusteringInput(const AnchorFeatures& anchors, int target_superg,
                          const std::string& method) {
  const std::string where = "clustering '" + method + "'";
  if (anchors.size() == 0) throw Error(where, "no anchors to cluster");
  if (target_superg < 1)
    throw Error(where,
                "target number of SuperGs must be >= 1, got " + std::to_string(target_superg));
  if (anchors.positions.cols() != 3)
    throw Error(where,
                "positions must have 3 columns, got " + std::to_string(anchors.positions.cols()));
  CheckBlock(anchors.positions, "positions", anchors.size(), where);
  CheckBlock(anchors.geometry, "geometry features", anchors.size(), where);
  CheckBlock(anchors.segmentation, "segmentation features", anchors.size(), where);
}

SuperGAssignment CompactAssignment(const std::vector<int>& labels) {
  SuperGAssignment out;
  out.superg_of_anchor.reserve(labels.size());
  std::unordered_map<int, int> index_of_label;
  for (const int label : labels) {
    const auto [it, inserted] = index_of_label.emplace(label, out.num_superg);
    if (inserted) ++out.num_superg;
    out.superg_of_anchor.push_back(it->second);
  }
  return out;
}

}  // namespace sg
