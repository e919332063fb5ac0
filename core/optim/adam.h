// Adam over the tensors of a ParameterStore, as torch.optim.Adam (which 3DGS and Scaffold-GS use):
//   m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,
//   x -= lr * m_hat / (sqrt(v_hat) + eps),  m_hat = m / (1 - b1^t),  v_hat = v / (1 - b2^t),
// with t the tensor's own step count. Each tensor has its own settings and learning-rate schedule.
// The moments are store companions ("adam.m", "adam.v"), so they follow KeepRows (kept rows keep
// theirs) and AppendRows (new rows start at zero), as 3DGS's densification does.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/optim/parameter_store.h"

namespace sg {

// 3DGS get_expon_lr_func: the rate at `step` interpolates log-linearly from lr_init (step 0) to
// lr_final (step >= max_steps), times a delay factor that rises from lr_delay_mult at step 0 to 1
// at lr_delay_steps along sin(pi/2 * step / lr_delay_steps) (no delay when lr_delay_steps <= 0).
// max_steps <= 0 or lr_final == lr_init gives lr_init throughout; negative steps give 0, as there.
struct ExponentialSchedule {
  double lr_init = 1e-3;  // torch.optim.Adam's default rate
  double lr_final = 1e-3;
  int64_t lr_delay_steps = 0;
  double lr_delay_mult = 1.0;
  int64_t max_steps = 0;

  static ExponentialSchedule Constant(double lr) { return {lr, lr, 0, 1.0, 0}; }
  double At(int64_t step) const;
  // Rates must be >= 0, and > 0 when they differ (the interpolation is in log space).
  void Validate(const std::string& where) const;
};

struct AdamSettings {
  ExponentialSchedule lr;
  double beta1 = 0.9;    // torch.optim.Adam
  double beta2 = 0.999;  // torch.optim.Adam
  double eps = 1e-8;     // torch.optim.Adam; 3DGS sets 1e-15 for its Gaussians
  void Validate(const std::string& where) const;  // betas in [0, 1), eps > 0
};

class Adam {
 public:
  // `defaults` apply to every tensor without settings of its own, including tensors added later.
  explicit Adam(ParameterStore& store, AdamSettings defaults = {});

  void Configure(const std::string& tensor, const AdamSettings& settings);
  const AdamSettings& Settings(int tensor) const;

  // One step. gradients[i] is the gradient of store tensor i (its layout) or nullptr, which leaves
  // that tensor, its moments and its step count untouched. Every gradient is checked before any
  // update, so a non-finite one (an sg::Error naming the tensor and element) changes nothing.
  void Step(const std::vector<const double*>& gradients);

  // Completed Step calls. The schedules are evaluated at the 1-based number of the step being
  // taken (iteration() + 1), like 3DGS's update_learning_rate(iteration) in its training loop.
  int64_t iteration() const { return iteration_; }
  void set_iteration(int64_t iteration) { iteration_ = iteration; }  // to resume a run
  int64_t StepCount(int tensor) const;  // steps this tensor took (the t of the bias corrections)
  void SetStepCount(int tensor, int64_t count);  // to resume a run
  double NextLearningRate(int tensor) const;     // the rate the next Step would use
  // Multiplies every tensor's learning rate from now on (the divergence guard lowers them).
  void ScaleLearningRates(double factor);
  double learning_rate_scale() const { return lr_scale_; }

  // The moments (same layout as the tensor), zero-filled if the tensor never stepped.
  const double* FirstMoment(int tensor) { return store_.Companion(tensor, kFirstMoment); }
  const double* SecondMoment(int tensor) { return store_.Companion(tensor, kSecondMoment); }

  static constexpr const char* kFirstMoment = "adam.m";
  static constexpr const char* kSecondMoment = "adam.v";

 private:
  friend void SaveAdamCounters(const Adam&, std::map<std::string, std::string>*);
  friend void LoadAdamCounters(const std::map<std::string, std::string>&, const std::string&,
                               Adam*);

  ParameterStore& store_;
  AdamSettings defaults_;
  std::map<std::string, AdamSettings> settings_;  // by name, so settings may precede the tensor
  std::vector<int64_t> step_counts_;              // by tensor index, grown on demand
  int64_t iteration_ = 0;
  double lr_scale_ = 1.0;
};

// Adam's counters (iteration, each tensor's step count, the learning-rate scale) as checkpoint
// metadata under "adam.*" keys, so that a resumed run steps exactly as an uninterrupted one; the
// moments travel with the store as companions. Loading names `where` (the checkpoint) in errors.
void SaveAdamCounters(const Adam& adam, std::map<std::string, std::string>* metadata);
void LoadAdamCounters(const std::map<std::string, std::string>& metadata, const std::string& where,
                      Adam* adam);

}  // namespace sg
