// Full-batch minimisation of one scalar-objective cost (losses/costs/scalar_objective_cost.h form:
// one residual r with r^2 / 2 = L) over store tensors with Ceres' GradientProblemSolver (line-
// search L-BFGS). For objectives that are one batch anyway, such as stage 2 on all anchors: a
// quasi-Newton step uses the curvature Adam ignores, so it may need far fewer evaluations.
//
// The tensors are copied into one flat vector for the solver and the result back; the cost's
// gradient is J^T r (exactly dL/dx for the scalar-objective form). Progress shows the iteration,
// the objective and the gradient norm.
#pragma once

#include <ceres/cost_function.h>

#include <string>
#include <vector>

#include "core/optim/parameter_store.h"

namespace sg {

struct FullBatchOptions {
  int max_iterations = 100;
  int lbfgs_rank = 20;  // Ceres' max_lbfgs_rank default
  std::string stage = "full batch";
  bool show_progress = true;
};

struct FullBatchResult {
  int iterations = 0;
  int evaluations = 0;      // cost and gradient evaluations, line searches included
  int restarts = 0;         // solves restarted after a line search found no decrease
  double initial_cost = 0;  // r^2 / 2
  double final_cost = 0;
  std::string termination;  // Ceres' message
};

// Minimises `cost` (one residual; its parameter blocks are the named tensors, in order) and
// writes the minimiser into the store. Throws an sg::Error naming `options.stage` when a
// parameter block's size does not match its tensor or the solve fails.
FullBatchResult MinimizeFullBatch(const ceres::CostFunction& cost,
                                  const std::vector<std::string>& tensors, ParameterStore* store,
                                  const FullBatchOptions& options);

}  // namespace sg
