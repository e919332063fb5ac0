// The `learned` clustering plugin: the paper's clustering network (clustering_network.h) trained
// with the Adam driver on L_recon + L_compact (clustering_cost.h), then its hard assignment.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "clustering/clustering_cost.h"
#include "clustering/clustering_method.h"
#include "clustering/clustering_network.h"
#include "core/config/config.h"
#include "core/optim/parameter_store.h"

namespace sg {

struct LearnedClusteringOptions {
  ClusteringNetworkOptions network;    // stage2.k, unrolled_iterations, mlp_hidden, use_f_*
  ClusteringLossWeights weights;       // stage2.lambda_*
  int iterations = 0;                  // stage2.iterations
  double lr = 0, lr_final_factor = 1;  // stage2.lr, lr_final_factor
  int anchor_batch = 0;                // stage2.anchor_batch (0: all anchors)
  uint64_t seed = 0;                   // stage2.seed
  std::string optimizer = "adam";      // stage2.optimizer: adam | lbfgs (full batch)
  bool double_precision = false;       // stage2.precision: the Adam steps' network in double
  static LearnedClusteringOptions FromConfig(const Config& config);
};

class LearnedClustering : public ClusteringMethod {
 public:
  explicit LearnedClustering(const Config& config)
      : options_(LearnedClusteringOptions::FromConfig(config)) {}
  SuperGAssignment Cluster(const AnchorFeatures& anchors, int target_superg) override;
  // The trained network's tensors, for checkpoint 2.
  const ParameterStore* parameters() const override { return store_.get(); }
  void SetCheckpoints(LoopCheckpoints checkpoints) override {
    checkpoints_ = std::move(checkpoints);
  }

 private:
  LearnedClusteringOptions options_;
  std::unique_ptr<ParameterStore> store_;
  LoopCheckpoints checkpoints_;
};

}  // namespace sg
