// A short stage-1 config for tests: anchor growing and pruning inside its window, and a
// checkpoint every 10 iterations.
#pragma once

#include <string>

#include "core/config/config.h"

namespace sg::testing {

inline Config ShortStage1(int iterations) {
  Config c;
  c.Set("stage1.iterations", std::to_string(iterations), "test");
  c.Set("stage1.densify_stats_start", "2", "test");
  c.Set("stage1.densify_from", "6", "test");
  c.Set("stage1.densify_interval", "4", "test");
  c.Set("stage1.densify_until", "30", "test");
  c.Set("stage1.prune_min_visits", "3", "test");
  c.Set("stage1.densify_grad_threshold", "0.00002", "test");
  c.Set("stage1.checkpoint_every", "10", "test");
  return c;
}

}  // namespace sg::testing
