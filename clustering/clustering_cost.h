// The stage-2 objective of the clustering network on a batch of anchors, as a Ceres cost over the
// network's tensors (ClusteringNetwork::TensorNames), in the scalar-objective form:
//   L = lambda_x L_recon,x + lambda_g L_recon,f^g + lambda_s L_recon,f^s + lambda_c L_compact,
//   L_recon,e = 1/B sum_i |e_i - sum_{j in N_i} A_ij ê_j|          (paper, after SPNet)
//   L_compact = 1/B sum_i sum_{j in N_i} A_ij |x_i - x̂_j|
// on the final A and centres of the T unrolled refinements, differentiated through all of them.
// L_compact is the soft form of the paper's sum over each SuperG's anchors, averaged over anchors
// rather than SuperGs so that its scale does not depend on N / S. Norms are sqrt(|.|² + 1e-12).
#pragma once

#include <vector>

#include "clustering/clustering_network.h"
#include "losses/costs/scalar_objective_cost.h"

namespace sg {

struct ClusteringLossWeights {
  double recon_x = 1.0, recon_geometry = 1.0, recon_segmentation = 1.0, compact = 1.0;
};

class ClusteringCost : public ScalarObjectiveCost {
 public:
  // `data` and `network` must outlive the cost; `batch` lists anchor indices.
  ClusteringCost(const ClusteringData& data, const ClusteringNetwork& network,
                 std::vector<int> batch, const ClusteringLossWeights& weights,
                 bool double_precision = false);

  struct Terms {
    double recon_x = 0, recon_geometry = 0, recon_segmentation = 0, compact = 0;
  };
  const Terms& last() const { return last_; }  // unweighted, from the last evaluation

 protected:
  bool EvaluateObjective(double const* const* parameters, double* objective,
                         double** gradients) const override;

 private:
  template <typename S>
  bool EvaluateAs(double const* const* parameters, double* objective, double** gradients) const;

  const ClusteringData& data_;
  const ClusteringNetwork& network_;
  std::vector<int> batch_;
  ClusteringLossWeights weights_;
  bool double_precision_;
  mutable Terms last_;
};

}  // namespace sg
