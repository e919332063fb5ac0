#include "core/optim/divergence_guard.h"

#include <algorithm>
#include <iostream>

#include "core/error.h"

namespace sg {

DivergenceGuard::DivergenceGuard(ParameterStore& store, Adam& adam, DivergenceGuardOptions options)
    : store_(store), adam_(adam), options_(std::move(options)) {
  if (options_.snapshot_every < 1 || options_.max_failures < 1 ||
      !(options_.lr_factor > 0 && options_.lr_factor < 1))
    throw Error(
        options_.stage,
        "divergence guard: snapshot_every and max_failures must be >= 1, lr_factor in (0, 1)");
}

void DivergenceGuard::Take(int64_t iteration) {
  const int n = store_.NumTensors();
  tensors_.assign(n, {});
  step_counts_.assign(n, 0);
  for (int t = 0; t < n; ++t) {
    const TensorView v = store_.Get(t);
    tensors_[t].values.assign(v.data, v.data + v.size());
    for (const auto& [key, cols] : store_.Companions(t)) {
      const double* c = store_.FindCompanion(t, key);
      tensors_[t].companions.push_back(
          {key, cols, std::vector<double>(c, c + static_cast<int64_t>(v.rows) * cols)});
    }
    step_counts_[t] = adam_.StepCount(t);
  }
  adam_iteration_ = adam_.iteration();
  snapshot_iteration_ = iteration;
  snapshot_layout_ = store_.layout_version();
  failures_ = 0;
}

void DivergenceGuard::BeforeStep(int64_t iteration) {
  if (snapshot_iteration_ < 0 || store_.layout_version() != snapshot_layout_ ||
      iteration - snapshot_iteration_ >= options_.snapshot_every)
    Take(iteration);
}

int64_t DivergenceGuard::Recover(int64_t iteration, const std::string& what) {
  if (snapshot_iteration_ < 0 || store_.layout_version() != snapshot_layout_)
    throw Error(options_.stage, "non-finite step at iteration " + std::to_string(iteration) +
                                    " with no snapshot to return to (" + what + ")");
  if (++failures_ > options_.max_failures)
    throw Error(options_.stage,
                "diverged: " + std::to_string(options_.max_failures + 1) +
                    " non-finite steps since iteration " + std::to_string(snapshot_iteration_) +
                    ", even with the learning rates lowered to " +
                    std::to_string(adam_.learning_rate_scale()) + "x (last: " + what +
                    "); lower the learning rates or check the inputs");
  for (int t = 0; t < store_.NumTensors(); ++t) {
    const TensorView v = store_.Get(t);
    std::copy(tensors_[t].values.begin(), tensors_[t].values.end(), v.data);
    for (const TensorCopy::Companion& c : tensors_[t].companions)
      std::copy(c.values.begin(), c.values.end(), store_.Companion(t, c.key, c.cols));
    adam_.SetStepCount(t, step_counts_[t]);
  }
  adam_.set_iteration(adam_iteration_);
  adam_.ScaleLearningRates(options_.lr_factor);
  ++total_recoveries_;
  std::cout << options_.stage << ": non-finite step at iteration " << iteration << " (" << what
            << "); rolled back to iteration " << snapshot_iteration_ << ", learning rates now x"
            << adam_.learning_rate_scale() << std::endl;
  return snapshot_iteration_;
}

}  // namespace sg
