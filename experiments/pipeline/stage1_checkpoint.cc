#include "experiments/pipeline/stage1_checkpoint.h"

#include <algorithm>
#include <iomanip>
#include <sstream>
#include <vector>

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

fs::path Stage1CheckpointPath(const fs::path& run, int64_t iteration) {
  std::ostringstream name;
  name << "stage1_" << std::setw(8) << std::setfill('0') << iteration << ".ckpt";
  return run / "checkpoints" / name.str();
}

fs::path LatestStage1Checkpoint(const fs::path& run) {
  if (fs::exists(Stage1CheckpointPath(run))) return Stage1CheckpointPath(run);
  fs::path latest;
  if (!fs::is_directory(run / "checkpoints")) return latest;
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("stage1_", 0) == 0 && e.path().extension() == ".ckpt" &&
        (latest.empty() || name > latest.filename().string()))
      latest = e.path();
  }
  return latest;
}

void PruneStage1Checkpoints(const fs::path& run, int keep) {
  if (keep <= 0 || !fs::is_directory(run / "checkpoints")) return;
  std::vector<fs::path> intermediate;
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("stage1_", 0) == 0 && e.path().extension() == ".ckpt")
      intermediate.push_back(e.path());
  }
  std::sort(intermediate.begin(), intermediate.end());  // zero-padded iterations sort by name
  for (size_t i = 0; i + keep < intermediate.size(); ++i) fs::remove(intermediate[i]);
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
