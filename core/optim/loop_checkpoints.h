// Intermediate checkpoints of a training loop that runs inside a plugin (the learned clustering of
// stage 2, the learned language field of stage 3). The pipeline says how often and where they
// go, and on --resume names the one to continue from; the plugin's loop saves and restores what
// makes the resumed run equal the uninterrupted one: its store with Adam's moments, Adam's
// counters and the view sampler's state. The final state is the pipeline's to save, as before.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>

#include "core/optim/adam.h"
#include "core/optim/parameter_store.h"
#include "core/optim/stochastic_driver.h"
#include "core/optim/training_loop.h"

namespace sg {

struct LoopCheckpoints {
  int every = 0;  // iterations between checkpoints; 0: none
  // Writes one checkpoint: the iteration just done, the loop's metadata (Adam's counters, the
  // sampler) and its store. The pipeline adds its own metadata (stage, config).
  std::function<void(int64_t iteration, const std::map<std::string, std::string>& metadata,
                     const ParameterStore& store)>
      write;
  std::filesystem::path resume;  // the checkpoint to continue from; empty: start afresh
  int64_t stop_after = -1;       // leave after this iteration's checkpoint (tests, job limits)
  bool resuming() const { return !resume.empty(); }
};

// Arms a loop over `store`, `adam` and `sampler`: when resuming, copies the checkpoint's tensors
// and companions into the store (the same names and shapes, else an error naming the file),
// restores Adam's counters and the sampler, and sets loop->first_iteration; then sets
// loop->checkpoint_every, loop->stop_after and hooks->checkpoint to write intermediate ones.
void ArmLoopCheckpoints(const LoopCheckpoints& checkpoints, ParameterStore* store, Adam* adam,
                        ViewSampler* sampler, TrainingLoopOptions* loop, TrainingHooks* hooks);

}  // namespace sg
