#include "clustering/learned_clustering.h"

#include <iomanip>
#include <iostream>
#include <numeric>
#include <sstream>

#include "clustering/clustering_cost.h"
#include "core/error.h"
#include "core/optim/adam.h"
#include "core/optim/full_batch.h"
#include "core/optim/stochastic_driver.h"
#include "core/optim/training_loop.h"

namespace sg {

LearnedClusteringOptions LearnedClusteringOptions::FromConfig(const Config& c) {
  LearnedClusteringOptions o;
  o.network.k = static_cast<int>(c.GetInt("stage2.k"));
  o.network.unrolled = static_cast<int>(c.GetInt("stage2.unrolled_iterations"));
  o.network.hidden = static_cast<int>(c.GetInt("stage2.mlp_hidden"));
  o.network.use_f_phi = c.GetBool("stage2.use_f_phi");
  o.network.use_f_varphi = c.GetBool("stage2.use_f_varphi");
  o.network.use_f_psi = c.GetBool("stage2.use_f_psi");
  o.weights.recon_x = c.GetDouble("stage2.lambda_recon_x");
  o.weights.recon_geometry = c.GetDouble("stage2.lambda_recon_geometry");
  o.weights.recon_segmentation = c.GetDouble("stage2.lambda_recon_segmentation");
  o.weights.compact = c.GetDouble("stage2.lambda_compact");
  o.iterations = static_cast<int>(c.GetInt("stage2.iterations"));
  o.lr = c.GetDouble("stage2.lr");
  o.lr_final_factor = c.GetDouble("stage2.lr_final_factor");
  o.anchor_batch = static_cast<int>(c.GetInt("stage2.anchor_batch"));
  o.seed = static_cast<uint64_t>(c.GetInt("stage2.seed"));
  o.optimizer = c.GetString("stage2.optimizer");
  o.double_precision = c.GetString("stage2.precision") == "double";
  if (o.optimizer == "lbfgs" && o.anchor_batch > 0)
    throw Error("stage2.anchor_batch",
                "must be 0 with stage2.optimizer lbfgs (a full-batch solve)");
  return o;
}

SuperGAssignment LearnedClustering::Cluster(const AnchorFeatures& anchors, int target_superg) {
  CheckClusteringInput(anchors, target_superg, "learned");
  const LearnedClusteringOptions& o = options_;
  const ClusteringData data = PrepareClusteringData(anchors, target_superg, o.network.k);
  const ClusteringNetwork network(o.network, static_cast<int>(data.g.cols()),
                                  static_cast<int>(data.s.cols()));
  std::mt19937_64 rng(o.seed);
  store_ = std::make_unique<ParameterStore>();
  ParameterStore& store = *store_;
  network.AddTensors(&store, rng);

  const int iterations = o.iterations;
  AdamSettings settings;
  settings.lr = {o.lr, o.lr * o.lr_final_factor, 0, 1.0, iterations};
  Adam adam(store, settings);
  auto assign = [&] {
    std::vector<const double*> parameters;
    for (const std::string& name : network.TensorNames())
      parameters.push_back(store.Get(name).data);
    return network.Assign(data, parameters.data());
  };
  if (o.optimizer == "lbfgs") {
    if (checkpoints_.resuming())
      throw Error("--resume", "stage2.optimizer lbfgs solves in one go and has no checkpoints");
    std::vector<int> all(data.anchors());
    std::iota(all.begin(), all.end(), 0);
    // In double: the line search compares objectives that differ in their last float digits.
    const ClusteringCost cost(data, network, all, o.weights, /*double_precision=*/true);
    FullBatchOptions solve;
    solve.max_iterations = iterations;
    solve.stage = "stage 2 (L-BFGS)";
    const FullBatchResult r = MinimizeFullBatch(cost, network.TensorNames(), &store, solve);
    std::cerr << "stage 2: L-BFGS " << r.iterations << " iterations, " << r.evaluations
              << " evaluations, loss " << r.initial_cost << " -> " << r.final_cost << " ("
              << r.termination << ")\n";
    return assign();
  }

  // Anchor batches: a seeded permutation cut into pieces of stage2.anchor_batch (0: all anchors),
  // one residual block ("view") each; the driver samples one per step.
  const int n = data.anchors();
  const int batch = o.anchor_batch > 0 ? std::min(n, o.anchor_batch) : n;
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::vector<int>> batches;
  for (int at = 0; at < n; at += batch)
    batches.emplace_back(order.begin() + at, order.begin() + std::min(n, at + batch));
  const ClusteringLossWeights& weights = o.weights;
  std::vector<ClusteringCost*> costs(batches.size());
  StochasticDriver driver(store, adam, [&](ceres::Problem&, StochasticDriver& drv) {
    for (size_t b = 0; b < batches.size(); ++b) {
      costs[b] = new ClusteringCost(data, network, batches[b], weights, o.double_precision);
      drv.AddResidualBlock(static_cast<int>(b), costs[b], nullptr, network.TensorNames());
    }
  });
  TrainingLoopOptions run;
  run.iterations = iterations;
  run.stage = "stage 2";
  TrainingHooks hooks;
  ViewSampler sampler(o.seed);
  ArmLoopCheckpoints(checkpoints_, &store, &adam, &sampler, &run, &hooks);
  hooks.detail = [&] {  // the terms of every batch at its last step, unweighted
    ClusteringCost::Terms sum;
    for (const ClusteringCost* cost : costs) {
      sum.recon_x += cost->last().recon_x / costs.size();
      sum.recon_geometry += cost->last().recon_geometry / costs.size();
      sum.recon_segmentation += cost->last().recon_segmentation / costs.size();
      sum.compact += cost->last().compact / costs.size();
    }
    std::ostringstream s;
    s << std::fixed << std::setprecision(4) << "recon x " << sum.recon_x << " f^g "
      << sum.recon_geometry << " f^s " << sum.recon_segmentation << " compact " << sum.compact;
    return s.str();
  };
  Train(driver, sampler, run, hooks);

  return assign();
}

}  // namespace sg
