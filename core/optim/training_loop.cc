#include "core/optim/training_loop.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/phase_profile.h"
#include "core/progress.h"

namespace sg {
namespace {

constexpr const char* kWhere = "training loop";
// What a step spends outside its named phases: the Ceres evaluation around the cost, gathering
// the gradients, the sampler, the divergence guard's snapshot, smoothing and the progress line.
constexpr const char* kStepPhase = kTrainingStepPhase;
constexpr const char* kAfterStepPhase = "after step (growing, densification)";

std::string ProgressDetail(const TrainingHooks& hooks, const TrainingResult& r) {
  std::ostringstream line;
  line << "loss " << std::setprecision(6) << r.ema_loss << std::fixed;
  bool group = false;
  for (size_t t = 0; t < hooks.tracked.size(); ++t) {
    if (!hooks.tracked[t].unweighted_loss) continue;
    line << (group ? " " : " (unweighted: ") << hooks.tracked[t].name << " "
         << std::setprecision(hooks.tracked[t].precision) << r.ema_values[t];
    group = true;
  }
  if (group) line << ")";
  for (size_t t = 0; t < hooks.tracked.size(); ++t) {
    if (hooks.tracked[t].unweighted_loss) continue;
    line << " " << hooks.tracked[t].name << " " << std::setprecision(hooks.tracked[t].precision)
         << r.ema_values[t];
  }
  if (hooks.detail) {
    const std::string extra = hooks.detail();
    if (!extra.empty()) line << " " << extra;
  }
  return line.str();
}

}  // namespace

TrainingResult Train(StochasticDriver& driver, ViewSampler& sampler,
                     const TrainingLoopOptions& options, const TrainingHooks& hooks) {
  if (options.iterations < 0) throw Error(kWhere, "negative iteration count");
  if (options.first_iteration < 1) throw Error(kWhere, "the first iteration is 1 or later");
  if (!(options.loss_ema > 0.0 && options.loss_ema <= 1.0))
    throw Error(kWhere, "loss_ema must lie in (0, 1]");
  if (!hooks.tracked.empty() && !hooks.values)
    throw Error(kWhere, "tracked values without a hook that gives them");

  ParameterStore& store = driver.store();
  Progress progress(options.stage, static_cast<int>(options.first_iteration - 1));
  DivergenceGuardOptions guard_options = options.guard;
  guard_options.stage = options.stage;
  DivergenceGuard guard(store, driver.adam(), guard_options);
  std::vector<int> views = driver.Views();
  uint64_t built = store.layout_version();
  const double a = options.loss_ema, b = 1.0 - options.loss_ema;

  TrainingResult result;
  result.ema_values.assign(hooks.tracked.size(), 0.0);
  const ActivePhaseProfile profile(&result.phases);
  for (int64_t it = options.first_iteration; it <= options.iterations; ++it) {
    ScopedPhase step(kStepPhase);
    if (hooks.before_step) hooks.before_step(it);
    const int view = sampler.Next(views);
    if (options.divergence_guard) guard.BeforeStep(it);
    try {
      result.last_loss = driver.Step(view);
    } catch (const NonFiniteError& e) {
      if (!options.divergence_guard) throw;
      it = guard.Recover(it, e.what()) - 1;
      continue;
    }
    const bool fresh = it == options.first_iteration;
    result.ema_loss = fresh ? result.last_loss : a * result.last_loss + b * result.ema_loss;
    if (hooks.values) {
      const std::vector<double> values = hooks.values(view);
      if (values.size() != hooks.tracked.size())
        throw Error(kWhere, "the values hook gave " + std::to_string(values.size()) +
                                " values for " + std::to_string(hooks.tracked.size()) +
                                " tracked ones");
      for (size_t t = 0; t < values.size(); ++t)
        result.ema_values[t] = fresh ? values[t] : a * values[t] + b * result.ema_values[t];
    }
    ScopedPhase after(kAfterStepPhase);
    if (hooks.after_step) hooks.after_step(it, view);
    after.Stop();
    if (store.layout_version() != built) {
      ScopedPhase rebuild("problem rebuild");
      driver.Rebuild();
      views = driver.Views();
      built = store.layout_version();
    }
    result.iterations = it;
    const bool last = it == options.iterations;
    if (options.show_progress &&
        (last || (options.progress_every > 0 && it % options.progress_every == 0)))
      progress.Update(static_cast<int>(it), static_cast<int>(options.iterations),
                      ProgressDetail(hooks, result));
    const bool stop = it == options.stop_after && !last;
    step.Stop();
    ++result.profiled_steps;
    if (hooks.checkpoint &&
        (last || stop || (options.checkpoint_every > 0 && it % options.checkpoint_every == 0))) {
      ScopedPhase checkpoint("checkpoint");
      hooks.checkpoint(it, last);
    }
    if (stop) {
      result.stopped_early = true;
      return result;
    }
  }
  if (options.first_iteration > options.iterations) {
    result.iterations = options.iterations;
    if (hooks.checkpoint) hooks.checkpoint(options.iterations, true);
  }
  return result;
}

TrainingResult Train(StochasticDriver& driver, uint64_t seed, const TrainingLoopOptions& options,
                     const TrainingHooks& hooks) {
  ViewSampler sampler(seed);
  return Train(driver, sampler, options, hooks);
}

}  // namespace sg
