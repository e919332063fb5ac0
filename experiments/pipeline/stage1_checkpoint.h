// Stage-1 checkpoints and exact resumption. A checkpoint holds the model (anchors, decoders, Adam
// moments and growing statistics as store companions) and, as metadata, the resolved config, the
// voxel size, the view sampler's and the growing RNG's states and Adam's counters: a run resumed
// from iteration k continues exactly as the uninterrupted run would.
//
//   RUN/checkpoints/stage1_<iteration>.ckpt  every stage1.checkpoint_every iterations
//   RUN/checkpoints/stage1.ckpt              the final one, which stage 2 reads
#pragma once

#include <cstdint>
#include <filesystem>
#include <random>

#include "core/config/config.h"
#include "core/io/checkpoint.h"
#include "core/optim/adam.h"
#include "core/optim/parameter_store.h"
#include "core/optim/stochastic_driver.h"

namespace sg {

std::filesystem::path Stage1CheckpointPath(const std::filesystem::path& run);  // the final one
// The final stage-1 checkpoint of a run if there is one, else its latest intermediate one, or
// empty.
std::filesystem::path LatestStage1Checkpoint(const std::filesystem::path& run);

// What a stage-1 run carries from one iteration to the next besides Adam.
struct Stage1State {
  ParameterStore store;
  ViewSampler sampler{0};
  std::mt19937_64 grow_rng;
  double voxel_size = 0.0;
  int64_t first_iteration = 1;  // the next iteration to run
  CheckpointInfo resumed;       // the checkpoint it came from, when resumed
};

void SaveStage1Checkpoint(const std::filesystem::path& path, int64_t iteration,
                          const Config& config, const Stage1State& state, const Adam& adam);
// Fills an empty state from a checkpoint; Adam's counters are set by ResumeAdam once Adam exists.
void ReadStage1Checkpoint(const std::filesystem::path& path, Stage1State* state);
void ResumeAdam(const Stage1State& state, const std::filesystem::path& path, Adam* adam);

}  // namespace sg
