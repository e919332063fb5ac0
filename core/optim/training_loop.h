// The one training loop of the project: every stochastic stage (stage 1, the learned clustering
// of stage 2, the learned language field of stage 3) and `fit-gaussians` run on it. Per iteration:
//
//   before_step(it) -> view = sampler.Next -> guard snapshot -> driver.Step(view)
//   -> smoothed loss and tracked values -> after_step(it, view) -> Rebuild if the store's layout
//   changed -> progress line -> checkpoint(it, final)
//
// The loss and every tracked value are smoothed as 3DGS smooths its reported loss (ema = 0.4 loss
// + 0.6 ema), starting from the run's first value. A step whose loss or gradient is not finite is
// rolled back by the divergence guard (core/optim/divergence_guard.h). Checkpoints are taken every
// `checkpoint_every` iterations, at `stop_after` and at the last iteration; a run resumed past its
// last iteration takes only the final one.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/optim/divergence_guard.h"
#include "core/optim/stochastic_driver.h"
#include "core/phase_profile.h"

namespace sg {

// The phase that holds a step's time outside its named phases; one call per step.
inline constexpr const char* kTrainingStepPhase = "other (Ceres evaluation, loop)";

struct TrainingLoopOptions {
  std::string stage = "train";  // labels the progress line and the divergence guard's messages
  int64_t iterations = 0;       // the last iteration
  int64_t first_iteration = 1;  // above 1 when a run resumes from a checkpoint
  bool show_progress = true;
  int progress_every = 10;  // 3DGS refreshes its progress bar every 10 iterations
  double loss_ema = 0.4;    // weight of the newest value in the smoothed ones (3DGS)
  bool divergence_guard = true;
  DivergenceGuardOptions guard;  // its stage label is `stage`
  int checkpoint_every = 0;      // 0: only the final checkpoint (and the one at stop_after)
  int64_t stop_after = -1;       // leave after this iteration's checkpoint (tests, job limits)
};

// A per-step value smoothed like the loss and shown in the progress line: a loss term (shown in
// the "(unweighted: ...)" group: its value before its weight in the total) or a metric (PSNR).
struct TrackedValue {
  std::string name;
  bool unweighted_loss = false;
  int precision = 4;  // decimals in the progress line
};

struct TrainingHooks {
  std::vector<TrackedValue> tracked;
  // The tracked values of the step just taken, in the order of `tracked`.
  std::function<std::vector<double>(int view)> values;
  // Work before the view is drawn (e.g. raising the SH degree) and after the step (e.g. growing
  // anchors or densifying: the loop rebuilds the problem when the store's layout changed).
  std::function<void(int64_t iteration)> before_step;
  std::function<void(int64_t iteration, int view)> after_step;
  std::function<std::string()> detail;  // appended to the progress line (e.g. anchor count)
  std::function<void(int64_t iteration, bool final)> checkpoint;
};

struct TrainingResult {
  int64_t iterations = 0;  // the last iteration done
  double last_loss = 0.0;
  double ema_loss = 0.0;
  std::vector<double> ema_values;  // per tracked value
  bool stopped_early = false;      // left at stop_after
  // Wall time of the steps by phase (core/phase_profile.h) over `profiled_steps` steps; the
  // checkpoints' time is in it but not in the steps.
  PhaseProfile phases;
  int64_t profiled_steps = 0;
};

// Trains with views drawn by `sampler` (its state is the caller's, so checkpoints can store it).
TrainingResult Train(StochasticDriver& driver, ViewSampler& sampler,
                     const TrainingLoopOptions& options, const TrainingHooks& hooks = {});
// The same with a sampler seeded by `seed`.
TrainingResult Train(StochasticDriver& driver, uint64_t seed, const TrainingLoopOptions& options,
                     const TrainingHooks& hooks = {});

}  // namespace sg
