#include "losses/costs/scalar_objective_cost.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace sg {

ScalarObjectiveCost::ScalarObjectiveCost(const std::vector<int32_t>& parameter_block_sizes) {
  if (parameter_block_sizes.empty())
    throw Error("ScalarObjectiveCost", "needs at least one parameter block");
  for (size_t i = 0; i < parameter_block_sizes.size(); ++i) {
    if (parameter_block_sizes[i] <= 0)
      throw Error("ScalarObjectiveCost", "parameter block " + std::to_string(i) + " has size " +
                                             std::to_string(parameter_block_sizes[i]) +
                                             " (must be > 0)");
  }
  set_num_residuals(1);
  *mutable_parameter_block_sizes() = parameter_block_sizes;
}

bool ScalarObjectiveCost::Evaluate(double const* const* parameters, double* residuals,
                                   double** jacobians) const {
  double objective = 0.0;
  if (!EvaluateObjective(parameters, &objective, jacobians)) return false;
  if (!std::isfinite(objective) || objective < 0.0) return false;
  const double r = std::sqrt(2.0 * objective + kEpsilon);
  residuals[0] = r;
  if (jacobians != nullptr) {
    const double inv_r = 1.0 / r;
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    for (size_t i = 0; i < sizes.size(); ++i) {
      double* row = jacobians[i];
      if (row == nullptr) continue;
      for (int32_t k = 0; k < sizes[i]; ++k) row[k] *= inv_r;
    }
  }
  return true;
}

}  // namespace sg
