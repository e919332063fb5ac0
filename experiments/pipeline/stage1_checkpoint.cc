#include "experiments/pipeline/stage1_checkpoint.h"

#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "experiments/pipeline/run_folder.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

const std::string& Meta(const CheckpointInfo& info, const std::string& key, const fs::path& path) {
  const auto it = info.metadata.find(key);
  if (it == info.metadata.end()) throw Error(path, "checkpoint lacks '" + key + "'");
  return it->second;
}

}  // namespace

fs::path Stage1CheckpointPath(const fs::path& run) { return CheckpointPath(run, 1); }

fs::path LatestStage1Checkpoint(const fs::path& run) {
  if (fs::exists(Stage1CheckpointPath(run))) return Stage1CheckpointPath(run);
  return LatestIntermediateCheckpoint(run, 1);
}

void SaveStage1Checkpoint(const fs::path& path, int64_t iteration, const Config& config,
                          const Stage1State& state, const Adam& adam) {
  CheckpointInfo info = StageCheckpointInfo(1, iteration, config);
  std::ostringstream voxel;
  voxel << std::setprecision(17) << state.voxel_size;
  info.metadata["voxel_size"] = voxel.str();
  info.metadata["sampler"] = state.sampler.State();
  info.metadata["grow_rng"] = SaveEngineState(state.grow_rng);
  SaveAdamCounters(adam, &info.metadata);
  WriteCheckpoint(path, info, state.store);
}

void ReadStage1Checkpoint(const fs::path& path, Stage1State* out) {
  Stage1State& state = *out;
  state.resumed = ReadCheckpoint(path, &state.store);
  if (state.resumed.stage != 1)
    throw Error(path, "is a stage-" + std::to_string(state.resumed.stage) + " checkpoint");
  try {
    state.voxel_size = std::stod(Meta(state.resumed, "voxel_size", path));
  } catch (const std::logic_error&) {
    throw Error(path, "malformed voxel_size");
  }
  state.sampler.SetState(Meta(state.resumed, "sampler", path));
  LoadEngineState(Meta(state.resumed, "grow_rng", path), path.string(), &state.grow_rng);
  state.first_iteration = state.resumed.iteration + 1;
}

void ResumeAdam(const Stage1State& state, const fs::path& path, Adam* adam) {
  LoadAdamCounters(state.resumed.metadata, path.string(), adam);
}

}  // namespace sg
