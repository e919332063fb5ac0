#include "core/optim/full_batch.h"

#include <ceres/first_order_function.h>
#include <ceres/gradient_problem.h>
#include <ceres/gradient_problem_solver.h>
#include <ceres/iteration_callback.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/progress.h"

namespace sg {
namespace {

// The cost as a function of one flat vector: blocks at fixed offsets, cost r^2 / 2, gradient
// J^T r, the Jacobian row written straight into the gradient (a 1 x n block has its layout).
class FlatObjective final : public ceres::FirstOrderFunction {
 public:
  FlatObjective(const ceres::CostFunction& cost, std::vector<int> offsets, int size, int* calls)
      : cost_(cost), offsets_(std::move(offsets)), size_(size), calls_(calls) {}

  bool Evaluate(const double* x, double* value, double* gradient) const override {
    ++*calls_;
    std::vector<const double*> blocks;
    std::vector<double*> rows;
    for (const int offset : offsets_) {
      blocks.push_back(x + offset);
      rows.push_back(gradient ? gradient + offset : nullptr);
    }
    double r = 0;
    if (!cost_.Evaluate(blocks.data(), &r, gradient ? rows.data() : nullptr)) return false;
    *value = 0.5 * r * r;
    if (gradient)
      for (int i = 0; i < size_; ++i) gradient[i] *= r;
    return std::isfinite(*value);
  }
  int NumParameters() const override { return size_; }

 private:
  const ceres::CostFunction& cost_;
  std::vector<int> offsets_;
  int size_;
  int* calls_;
};

class ProgressCallback final : public ceres::IterationCallback {
 public:
  ProgressCallback(const std::string& stage, int total) : progress_(stage), total_(total) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    std::ostringstream detail;
    detail << "loss " << std::setprecision(6) << s.cost << " |gradient| " << std::setprecision(3)
           << s.gradient_norm << " step " << s.step_size;
    progress_.Update(std::min(s.iteration, total_), total_, detail.str());
    return ceres::SOLVER_CONTINUE;
  }

 private:
  Progress progress_;
  int total_;
};

}  // namespace

FullBatchResult MinimizeFullBatch(const ceres::CostFunction& cost,
                                  const std::vector<std::string>& tensors, ParameterStore* store,
                                  const FullBatchOptions& options) {
  if (cost.num_residuals() != 1)
    throw Error(options.stage, "a full-batch solve takes a one-residual (scalar-objective) cost");
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  if (sizes.size() != tensors.size())
    throw Error(options.stage, "the cost takes " + std::to_string(sizes.size()) +
                                   " parameter blocks, given " + std::to_string(tensors.size()));
  std::vector<int> offsets;
  int size = 0;
  for (size_t b = 0; b < tensors.size(); ++b) {
    if (store->Get(tensors[b]).size() != sizes[b])
      throw Error(options.stage, "tensor '" + tensors[b] + "' does not match the cost's block " +
                                     std::to_string(b));
    offsets.push_back(size);
    size += sizes[b];
  }
  std::vector<double> x(size);
  for (size_t b = 0; b < tensors.size(); ++b) {
    const TensorView t = store->Get(tensors[b]);
    std::copy(t.data, t.data + t.size(), x.begin() + offsets[b]);
  }

  FullBatchResult result;
  ceres::GradientProblem problem(new FlatObjective(cost, offsets, size, &result.evaluations));
  ceres::GradientProblemSolver::Options solver;
  solver.line_search_direction_type = ceres::LBFGS;
  solver.max_lbfgs_rank = options.lbfgs_rank;
  solver.max_num_iterations = options.max_iterations;
  solver.logging_type = ceres::SILENT;
  ProgressCallback progress(options.stage, options.max_iterations);
  if (options.show_progress) solver.callbacks.push_back(&progress);
  // A line search that finds no decrease (the objective has kinks, e.g. where an anchor's nearest
  // candidates change) ends a solve early; it is restarted from where it stopped with a fresh
  // curvature memory, until the iterations are spent or a restart makes no progress.
  ceres::GradientProblemSolver::Summary summary;
  result.initial_cost = -1;
  int done = 0;
  for (int restart = 0; done < options.max_iterations; ++restart) {
    solver.max_num_iterations = options.max_iterations - done;
    ceres::Solve(solver, problem, x.data(), &summary);
    if (!summary.IsSolutionUsable())
      throw Error(options.stage, "L-BFGS failed: " + summary.message);
    if (result.initial_cost < 0) result.initial_cost = summary.initial_cost;
    const int taken = static_cast<int>(summary.iterations.size()) - 1;
    done += taken;
    result.restarts = restart;
    // Out of iterations, failed, or a restart that gained nothing: a true minimum ends here too.
    if (summary.termination_type != ceres::CONVERGENCE || taken == 0 ||
        summary.final_cost >= summary.initial_cost)
      break;
  }
  for (size_t b = 0; b < tensors.size(); ++b) {
    const TensorView t = store->Get(tensors[b]);
    std::copy(x.begin() + offsets[b], x.begin() + offsets[b] + t.size(), t.data);
  }
  result.iterations = done;
  result.final_cost = summary.final_cost;
  result.termination = summary.message;
  return result;
}

}  // namespace sg
