#include "core/optim/stochastic_driver.h"

#include <ceres/cost_function.h>
#include <ceres/evaluation_callback.h>
#include <ceres/loss_function.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <utility>

#include "core/error.h"
#include "core/phase_profile.h"

namespace sg {
namespace {

constexpr const char* kWhere = "StochasticDriver";

std::string ViewWhere(int view) { return std::string(kWhere) + " view " + std::to_string(view); }

}  // namespace

std::string SaveEngineState(const std::mt19937_64& engine) {
  std::ostringstream out;
  out << engine;
  return out.str();
}

void LoadEngineState(const std::string& state, const std::string& what, std::mt19937_64* engine) {
  std::istringstream in(state);
  std::mt19937_64 e;
  in >> e;
  if (in.fail()) throw Error(what, "malformed random engine state");
  *engine = e;
}

int ViewSampler::Next(const std::vector<int>& views) {
  if (views.empty()) throw Error("ViewSampler", "no views to sample from");
  const uint64_t n = views.size();
  // Largest multiple of n that fits, so that every residue is equally likely.
  const uint64_t limit =
      std::numeric_limits<uint64_t>::max() - std::numeric_limits<uint64_t>::max() % n;
  uint64_t draw = rng_();
  while (draw >= limit) draw = rng_();
  return views[draw % n];
}

std::string ViewSampler::State() const { return SaveEngineState(rng_); }
void ViewSampler::SetState(const std::string& state) {
  LoadEngineState(state, "view sampler", &rng_);
}

StochasticDriver::StochasticDriver(ParameterStore& store, Adam& adam, BuildFn build,
                                   StochasticDriverOptions options)
    : store_(store), adam_(adam), build_(std::move(build)), options_(std::move(options)) {
  Rebuild();
}

StochasticDriver::~StochasticDriver() = default;

void StochasticDriver::Rebuild() {
  built_ = false;  // until the callback has finished: a half-built problem is never stepped
  // Views first: their plans point into the Problem that is about to go.
  views_.clear();
  tensor_of_block_.clear();
  problem_.reset();
  problem_ = std::make_unique<ceres::Problem>(options_.problem);
  for (int i = 0; i < store_.NumTensors(); ++i) {
    const TensorView t = store_.Get(i);
    if (t.size() == 0) continue;  // Ceres has no empty parameter blocks; nothing can use it
    problem_->AddParameterBlock(t.data, static_cast<int>(t.size()));
    tensor_of_block_[t.data] = i;
    const auto it = constant_.find(store_.Name(i));
    if (it != constant_.end() && it->second) problem_->SetParameterBlockConstant(t.data);
  }
  built_layout_ = store_.layout_version();
  plans_dirty_ = true;
  gradients_.assign(store_.NumTensors(), {});
  step_gradients_.assign(store_.NumTensors(), nullptr);
  if (build_) build_(*problem_, *this);
  if (store_.layout_version() != built_layout_)
    throw Error(kWhere, "the build callback changed the parameter store's layout");
  built_ = true;
}

void StochasticDriver::CheckLayout() const {
  if (store_.layout_version() != built_layout_)
    throw Error(kWhere,
                "the parameter store's layout changed (KeepRows, AppendRows or Add) since the "
                "problem was built; call Rebuild()");
}

ceres::ResidualBlockId StochasticDriver::AddResidualBlock(int view, ceres::CostFunction* cost,
                                                          ceres::LossFunction* loss,
                                                          const std::vector<std::string>& tensors) {
  // A refused block is deleted when the Problem would have owned it, so callers never leak.
  struct Owner {
    ceres::CostFunction* cost;
    ceres::LossFunction* loss;
    const ceres::Problem::Options& options;
    ~Owner() {
      if (options.cost_function_ownership == ceres::TAKE_OWNERSHIP) delete cost;
      if (options.loss_function_ownership == ceres::TAKE_OWNERSHIP) delete loss;
    }
  } owner{cost, loss, options_.problem};
  CheckLayout();
  std::vector<double*> blocks;
  for (const std::string& name : tensors) {
    const TensorView t = store_.Get(name);
    if (t.size() == 0)
      throw Error(ViewWhere(view),
                  "tensor '" + name + "' is empty and cannot be a parameter block");
    blocks.push_back(t.data);
  }
  if (cost == nullptr) throw Error(ViewWhere(view), "null cost function");
  const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
  if (sizes.size() != blocks.size())
    throw Error(ViewWhere(view), "the cost function takes " + std::to_string(sizes.size()) +
                                     " parameter blocks, given " + std::to_string(blocks.size()));
  for (size_t j = 0; j < sizes.size(); ++j) {
    if (sizes[j] != store_.Get(tensors[j]).size())
      throw Error(ViewWhere(view), "the cost function's parameter block " + std::to_string(j) +
                                       " has size " + std::to_string(sizes[j]) + " but tensor '" +
                                       tensors[j] + "' has " +
                                       std::to_string(store_.Get(tensors[j]).size()));
  }
  owner.cost = nullptr;
  owner.loss = nullptr;
  const ceres::ResidualBlockId id = problem_->AddResidualBlock(cost, loss, blocks);
  AssignToView(view, id);
  return id;
}

void StochasticDriver::AssignToView(int view, ceres::ResidualBlockId block) {
  views_[view].blocks.push_back(block);
  plans_dirty_ = true;
}

void StochasticDriver::SetConstant(const std::string& tensor, bool constant) {
  const TensorView t = store_.Get(tensor);  // checks the name
  constant_[tensor] = constant;
  if (problem_ && store_.layout_version() == built_layout_ && t.size() > 0) {
    if (constant)
      problem_->SetParameterBlockConstant(t.data);
    else
      problem_->SetParameterBlockVariable(t.data);
  }
  plans_dirty_ = true;
}

bool StochasticDriver::IsConstant(const std::string& tensor) const {
  store_.Index(tensor);
  const auto it = constant_.find(tensor);
  return it != constant_.end() && it->second;
}

void StochasticDriver::BuildPlans() {
  size_t max_residuals = 0, max_blocks = 0, max_jacobian = 0;
  for (auto& [key, view] : views_) {
    view.plans.clear();
    view.variable_tensors.clear();
    std::vector<char> touched(store_.NumTensors(), 0);
    for (const ceres::ResidualBlockId id : view.blocks) {
      BlockPlan plan;
      plan.cost = problem_->GetCostFunctionForResidualBlock(id);
      plan.loss = problem_->GetLossFunctionForResidualBlock(id);
      plan.num_residuals = plan.cost->num_residuals();
      problem_->GetParameterBlocksForResidualBlock(id, &plan.parameters);
      int64_t offset = 0;
      for (double* block : plan.parameters) {
        const auto it = tensor_of_block_.find(block);
        if (it == tensor_of_block_.end())
          throw Error(ViewWhere(key),
                      "a residual block uses a parameter block that is not a "
                      "tensor of the parameter store");
        const int tensor = it->second;
        if (problem_->HasManifold(block))
          throw Error(ViewWhere(key), "tensor '" + store_.Name(tensor) +
                                          "' has a manifold, which the Adam driver does not "
                                          "support (it steps in ambient coordinates)");
        plan.tensors.push_back(tensor);
        if (problem_->IsParameterBlockConstant(block)) {
          plan.jacobian.push_back(Jacobian::kNone);
          plan.jacobian_offset.push_back(-1);
          continue;
        }
        const bool first = !touched[tensor];
        if (first) {
          touched[tensor] = 1;
          view.variable_tensors.push_back(tensor);
          gradients_[tensor].resize(store_.Get(tensor).size());
        }
        // The first block of a view to touch a tensor sets its gradient, later ones add to it, so
        // there is no zeroing pass; a one-residual block (the scalar view costs) writes its
        // Jacobian row straight into the gradient, which is then scaled in place.
        if (first && plan.num_residuals == 1) {
          plan.jacobian.push_back(Jacobian::kIntoGradient);
          plan.jacobian_offset.push_back(-1);
          continue;
        }
        plan.jacobian.push_back(first ? Jacobian::kSetGradient : Jacobian::kAddToGradient);
        plan.jacobian_offset.push_back(offset);
        offset += static_cast<int64_t>(plan.num_residuals) * store_.Get(tensor).size();
      }
      max_residuals = std::max(max_residuals, static_cast<size_t>(plan.num_residuals));
      max_blocks = std::max(max_blocks, plan.parameters.size());
      max_jacobian = std::max(max_jacobian, static_cast<size_t>(offset));
      view.plans.push_back(std::move(plan));
    }
  }
  residuals_.resize(max_residuals);
  jacobians_.resize(max_jacobian);
  jacobian_pointers_.resize(max_blocks);
  plans_dirty_ = false;
}

const StochasticDriver::View& StochasticDriver::FindView(int view) const {
  const auto it = views_.find(view);
  if (it == views_.end())
    throw Error(ViewWhere(view),
                "no such view (the problem has " + std::to_string(views_.size()) + " views)");
  return it->second;
}

double StochasticDriver::EvaluateView(int view) {
  if (!built_)
    throw Error(kWhere, "the problem is not built (the last Rebuild() failed, or is running)");
  CheckLayout();
  if (plans_dirty_) BuildPlans();
  const View& v = FindView(view);
  if (options_.prepare_view) options_.prepare_view(view);
  if (options_.problem.evaluation_callback != nullptr)
    options_.problem.evaluation_callback->PrepareForEvaluation(true, true);

  std::fill(step_gradients_.begin(), step_gradients_.end(), nullptr);
  for (const int tensor : v.variable_tensors) step_gradients_[tensor] = gradients_[tensor].data();
  double cost = 0.0;
  for (size_t b = 0; b < v.plans.size(); ++b) {
    const BlockPlan& plan = v.plans[b];
    const size_t num_blocks = plan.parameters.size();
    bool any_variable = false;
    for (size_t j = 0; j < num_blocks; ++j) {
      switch (plan.jacobian[j]) {
        case Jacobian::kNone:
          jacobian_pointers_[j] = nullptr;
          break;
        case Jacobian::kIntoGradient:
          jacobian_pointers_[j] = gradients_[plan.tensors[j]].data();
          break;
        default:
          jacobian_pointers_[j] = jacobians_.data() + plan.jacobian_offset[j];
      }
      any_variable = any_variable || plan.jacobian[j] != Jacobian::kNone;
    }
    if (!plan.cost->Evaluate(plan.parameters.data(), residuals_.data(),
                             any_variable ? jacobian_pointers_.data() : nullptr))
      throw Error(ViewWhere(view),
                  "the cost function of residual block " + std::to_string(b) + " failed");
    double squared_norm = 0.0;
    for (int i = 0; i < plan.num_residuals; ++i) squared_norm += residuals_[i] * residuals_[i];
    double scale = 1.0;
    if (plan.loss != nullptr) {
      double rho[3];
      plan.loss->Evaluate(squared_norm, rho);
      cost += 0.5 * rho[0];
      scale = rho[1];  // d/dx 1/2 rho(|r|^2) = rho'(|r|^2) J^T r
    } else {
      cost += 0.5 * squared_norm;
    }
    for (size_t j = 0; j < num_blocks; ++j) {
      if (plan.jacobian[j] == Jacobian::kNone) continue;
      double* g = gradients_[plan.tensors[j]].data();
      const int64_t n = static_cast<int64_t>(gradients_[plan.tensors[j]].size());
      const double* jacobian = jacobian_pointers_[j];
      if (plan.jacobian[j] == Jacobian::kIntoGradient) {
        const double a = scale * residuals_[0];
        for (int64_t k = 0; k < n; ++k) g[k] *= a;
        continue;
      }
      int i = 0;
      if (plan.jacobian[j] == Jacobian::kSetGradient) {
        const double a = scale * residuals_[0];
        for (int64_t k = 0; k < n; ++k) g[k] = a * jacobian[k];
        i = 1;
      }
      for (; i < plan.num_residuals; ++i) {
        const double a = scale * residuals_[i];
        const double* row = jacobian + i * n;
        for (int64_t k = 0; k < n; ++k) g[k] += a * row[k];
      }
    }
  }
  if (!std::isfinite(cost)) throw NonFiniteError(ViewWhere(view), "cost not finite");
  return cost;
}

double StochasticDriver::Step(int view) {
  const double cost = EvaluateView(view);
  ScopedPhase phase("Adam");
  adam_.Step(step_gradients_);
  return cost;
}

const double* StochasticDriver::Gradient(int tensor) const {
  store_.Name(tensor);  // range check
  return tensor < static_cast<int>(step_gradients_.size()) ? step_gradients_[tensor] : nullptr;
}

std::vector<int> StochasticDriver::Views() const {
  std::vector<int> keys;
  for (const auto& [key, view] : views_) keys.push_back(key);
  return keys;
}

const std::vector<ceres::ResidualBlockId>& StochasticDriver::ResidualBlocks(int view) const {
  return FindView(view).blocks;
}

}  // namespace sg
