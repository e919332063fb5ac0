// The "scalar objective" form of a loss (docs/architecture.md, "How Ceres is used"): a per-view
// objective L >= 0 with its gradient, exposed to Ceres as one residual r = sqrt(2 L + eps) whose
// Jacobian rows are dL/dθ / r. Ceres' cost ½r² is then L + eps/2 and its gradient Jᵀr is exactly
// ∇L, so line-search solvers and the stochastic driver see the objective itself.
#pragma once

#include <ceres/cost_function.h>

#include <cstdint>
#include <vector>

namespace sg {

class ScalarObjectiveCost : public ceres::CostFunction {
 public:
  // Guards r = 0 (a perfect fit, where L = 0 and ∇L = 0) against 0/0. It is far below the
  // objectives that matter: for L >= 1e-3 the cost offset eps/2 is <= 5e-10 of L and the Jacobian
  // differs from ∇L / sqrt(2L) by <= eps / (4L) = 2.5e-10 relative; Jᵀr = ∇L holds for any eps.
  // It still bounds |J| <= |∇L| * 1e6, so rows stay finite whatever L does.
  static constexpr double kEpsilon = 1e-12;

  // One parameter block per entry (each size > 0), one residual. Throws sg::Error otherwise.
  explicit ScalarObjectiveCost(const std::vector<int32_t>& parameter_block_sizes);

  // Calls EvaluateObjective, writing the gradients straight into the Jacobian rows (a 1 x n
  // row-major Jacobian has the layout of its block) and scaling them by 1 / r. Returns false if
  // the objective fails, or is negative or not finite. Gradient entries are not scanned for NaN
  // (ceres::Problem does that; direct callers check what they need).
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const final;

 protected:
  // Writes L >= 0 to *objective and, when `gradients` is non-null, dL/d(parameters[i]) into every
  // entry of each non-null gradients[i] (same size and layout as block i; overwrite, do not
  // accumulate: the buffers hold garbage). Returns false when L cannot be evaluated.
  virtual bool EvaluateObjective(double const* const* parameters, double* objective,
                                 double** gradients) const = 0;
};

}  // namespace sg
