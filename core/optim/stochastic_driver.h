// Stochastic training over a ceres::Problem: the Problem holds the model (one parameter block per
// store tensor, the residual blocks, constness) so that full-batch solves and gradient checks use
// the same costs; each step evaluates only one view's residual blocks, by calling their
// CostFunction::Evaluate directly with the Problem's parameter pointers (Problem::Evaluate
// rebuilds a program and copies every parameter per call: for one view's block over 10M doubles
// it takes about 705 ms against 3.4 ms for the cost function itself, bench_driver), and applies
// an Adam step to the tensors that view touches. The loop around the steps is
// core/optim/training_loop.h.
//
// Per step: cost = sum over the view's blocks of 1/2 rho(|r|^2) (rho(s) = s without a loss
// function), gradient = sum of rho'(|r|^2) J^T r, as Problem::Evaluate computes them. Jacobians
// are requested only for non-constant tensors; buffers are sized when the view plans are built, so
// a step allocates nothing, and a one-residual block writes its Jacobian into the gradient.
//
// Not supported: manifolds (Adam steps in ambient coordinates; a tensor with one is refused),
// parameter bounds (not applied), parameter blocks that are not store tensors (refused).
#pragma once

#include <ceres/problem.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/optim/adam.h"
#include "core/optim/parameter_store.h"

namespace sg {

struct StochasticDriverOptions {
  // Options of every (re)built Problem. By default it owns the cost and loss functions added to
  // it, so a rebuild destroys the old ones and the build callback creates fresh ones. When it has
  // an evaluation_callback, each step calls PrepareForEvaluation(true, true) first.
  ceres::Problem::Options problem;
  // Called before a view's blocks are evaluated, e.g. to render the view into a shared cache.
  std::function<void(int view)> prepare_view;
};

// A random engine's state as text (the standard's operator<< form), and back; `what` names it in
// the error for a malformed state.
std::string SaveEngineState(const std::mt19937_64& engine);
void LoadEngineState(const std::string& state, const std::string& what, std::mt19937_64* engine);

// Uniform choice among views from a seeded std::mt19937_64, by rejection sampling rather than
// std::uniform_int_distribution (whose output the standard leaves to the library), so a seed
// gives the same sequence everywhere.
class ViewSampler {
 public:
  explicit ViewSampler(uint64_t seed) : rng_(seed) {}
  int Next(const std::vector<int>& views);  // an element of a non-empty list
  // The engine state as text, and back (to resume a run exactly); a malformed state is an error.
  std::string State() const;
  void SetState(const std::string& state);

 private:
  std::mt19937_64 rng_;
};

class StochasticDriver {
 public:
  // Adds the residual blocks of the problem being (re)built; typically calls AddResidualBlock.
  using BuildFn = std::function<void(ceres::Problem& problem, StochasticDriver& driver)>;

  // Builds the problem (Rebuild). The store and Adam must outlive the driver.
  StochasticDriver(ParameterStore& store, Adam& adam, BuildFn build,
                   StochasticDriverOptions options = {});
  StochasticDriver(const StochasticDriver&) = delete;
  StochasticDriver& operator=(const StochasticDriver&) = delete;
  ~StochasticDriver();

  // Recreates the Problem over the store's current pointers: one parameter block per non-empty
  // tensor (in store order), the constness set with SetConstant, then the build callback. Needed
  // after the store's layout changed (KeepRows, AppendRows, Add); Step refuses until then.
  void Rebuild();

  // Adds a residual block over the named tensors to the Problem and to `view`. Ownership passes as
  // with Problem::AddResidualBlock, also when the block is refused (wrong tensor names or sizes).
  ceres::ResidualBlockId AddResidualBlock(int view, ceres::CostFunction* cost,
                                          ceres::LossFunction* loss,
                                          const std::vector<std::string>& tensors);
  // Puts a block that was added to problem() directly into `view`. Blocks added outside the
  // build callback are gone after Rebuild.
  void AssignToView(int view, ceres::ResidualBlockId block);

  // Holds a tensor fixed (no Jacobian, no update), in this Problem and every rebuilt one.
  // Constness set on problem() inside the build callback is seen too, but only for that build;
  // set on problem() later, the view plans would miss it.
  void SetConstant(const std::string& tensor, bool constant = true);
  bool IsConstant(const std::string& tensor) const;

  // The view's cost and gradient (see Gradient) at the current parameters, without a step.
  double EvaluateView(int view);
  // EvaluateView, then an Adam step of the tensors it has gradients for. Returns the cost before
  // the step.
  double Step(int view);
  // The gradient of a tensor from the last EvaluateView/Step (its layout), or nullptr when that
  // view does not touch the tensor or the tensor is constant.
  const double* Gradient(int tensor) const;

  std::vector<int> Views() const;  // ascending
  const std::vector<ceres::ResidualBlockId>& ResidualBlocks(int view) const;
  ceres::Problem& problem() { return *problem_; }
  ParameterStore& store() { return store_; }
  Adam& adam() { return adam_; }

 private:
  // Where a parameter block's Jacobian goes and how it reaches the gradient.
  enum class Jacobian { kNone, kIntoGradient, kSetGradient, kAddToGradient };
  struct BlockPlan {
    const ceres::CostFunction* cost = nullptr;
    const ceres::LossFunction* loss = nullptr;
    int num_residuals = 0;
    std::vector<double*> parameters;
    std::vector<int> tensors;              // store index per parameter block
    std::vector<Jacobian> jacobian;        // per parameter block
    std::vector<int64_t> jacobian_offset;  // into jacobians_ (kSetGradient, kAddToGradient)
  };
  struct View {
    std::vector<ceres::ResidualBlockId> blocks;
    std::vector<BlockPlan> plans;
    std::vector<int> variable_tensors;  // with a gradient in this view
  };

  void CheckLayout() const;
  void BuildPlans();
  const View& FindView(int view) const;

  ParameterStore& store_;
  Adam& adam_;
  BuildFn build_;
  StochasticDriverOptions options_;
  std::unique_ptr<ceres::Problem> problem_;
  uint64_t built_layout_ = 0;
  bool built_ = false;  // the build callback completed
  std::map<int, View> views_;
  std::unordered_map<const double*, int> tensor_of_block_;
  std::map<std::string, bool> constant_;
  bool plans_dirty_ = true;

  // Reused across steps.
  std::vector<std::vector<double>> gradients_;  // by tensor
  std::vector<const double*> step_gradients_;   // by tensor, for Adam::Step
  std::vector<double> residuals_;
  std::vector<double> jacobians_;
  std::vector<double*> jacobian_pointers_;
};

}  // namespace sg
