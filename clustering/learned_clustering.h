// The `learned` clustering plugin: the paper's clustering network (clustering_network.h) trained
// with the Adam driver on L_recon + L_compact (clustering_cost.h), then its hard assignment.
// Config: stage2.k, unrolled_iterations, iterations, lr, lr_final_factor, mlp_hidden, use_f_phi,
// use_f_varphi, use_f_psi, lambda_*, anchor_batch, seed.
#pragma once

#include <memory>

#include "clustering/clustering_method.h"
#include "clustering/clustering_network.h"
#include "core/config/config.h"
#include "core/optim/parameter_store.h"

namespace sg {

class LearnedClustering : public ClusteringMethod {
 public:
  explicit LearnedClustering(const Config& config) : config_(config) {}
  SuperGAssignment Cluster(const AnchorFeatures& anchors, int target_superg) override;
  // The trained network's tensors, for checkpoint 2.
  const ParameterStore* parameters() const override { return store_.get(); }

 private:
  Config config_;
  std::unique_ptr<ParameterStore> store_;
};

}  // namespace sg
