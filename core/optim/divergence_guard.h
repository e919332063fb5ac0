// Recovery from a diverging step. Before every `snapshot_every`-th step (and after any change of
// the store's layout, e.g. anchor growing) the guard copies the store (values and every
// companion: Adam moments, growing statistics) and Adam's counters. A step whose loss or gradient
// is not finite (NonFiniteError, thrown before anything is updated) is recovered by restoring that
// copy, multiplying every learning rate by `lr_factor`, and logging it; training continues from
// the snapshot's iteration. After `max_failures` recoveries without a new snapshot in between, it
// stops with an Error saying so.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/optim/adam.h"
#include "core/optim/parameter_store.h"

namespace sg {

struct DivergenceGuardOptions {
  std::string stage = "train";  // names the stage in the log and the error
  int snapshot_every = 100;
  int max_failures = 5;
  double lr_factor = 0.5;
};

class DivergenceGuard {
 public:
  DivergenceGuard(ParameterStore& store, Adam& adam, DivergenceGuardOptions options = {});

  // Call before step `iteration` (1-based, increasing except after Recover).
  void BeforeStep(int64_t iteration);
  // After step `iteration` failed with `what`: restores the last snapshot and returns the
  // iteration to run next. Throws an Error after too many failures.
  int64_t Recover(int64_t iteration, const std::string& what);
  int recoveries() const { return total_recoveries_; }

 private:
  struct TensorCopy {
    std::vector<double> values;
    struct Companion {
      std::string key;
      int cols;
      std::vector<double> values;
    };
    std::vector<Companion> companions;
  };
  void Take(int64_t iteration);

  ParameterStore& store_;
  Adam& adam_;
  DivergenceGuardOptions options_;
  int64_t snapshot_iteration_ = -1;  // the first iteration after the snapshot
  uint64_t snapshot_layout_ = 0;
  int64_t adam_iteration_ = 0;
  std::vector<int64_t> step_counts_;
  std::vector<TensorCopy> tensors_;
  int failures_ = 0;  // since the snapshot
  int total_recoveries_ = 0;
};

}  // namespace sg
