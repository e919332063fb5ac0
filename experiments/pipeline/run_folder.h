// The outputs of a run folder, written the same way by every stage, `fit-gaussians` and `eval`:
//
//   RUN/config.yaml              the run's base config (stage 1, fit-gaussians)
//   RUN/checkpoints/stageN.ckpt  checkpoints (StageCheckpointInfo: stage, iteration, config)
//   RUN/checkpoints/stageN_<iteration>.ckpt  intermediate ones, every stageN.checkpoint_every
//                                iterations of a stage that trains, for --resume
//   RUN/<folder>/                stage1/, stage2/, stage3/, eval/<protocol>/: metrics.json, a
//                                Markdown page, config.yaml (the config it ran with), previews/
//
// Each <folder> is written into a staging folder and appears complete or not at all (Commit).
// While a command writes a run it holds the run's FolderLock (core/io/folder_lock.h).
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/config/config.h"
#include "core/io/checkpoint.h"
#include "core/io/file.h"
#include "core/optim/loop_checkpoints.h"
#include "core/view.h"
#include "experiments/pipeline/document.h"

namespace sg {

class StageFolder {
 public:
  // Replaces an earlier folder of the same name when committed.
  explicit StageFolder(std::filesystem::path final_path);

  const std::filesystem::path& path() const { return staged_.path(); }  // write files here
  const std::filesystem::path& final_path() const { return staged_.final_path(); }
  std::filesystem::path Preview(const View& view) const;  // previews/<view>.png
  // Writes metrics.json, the page as `page_name` (Markdown) and config.yaml, then commits.
  void Commit(const nlohmann::json& metrics, const Document& page, const std::string& page_name,
              const Config& config);

 private:
  StagedDirectory staged_;
};

// The metadata every stage checkpoint carries.
CheckpointInfo StageCheckpointInfo(int stage, int64_t iteration, const Config& config);
std::filesystem::path CheckpointPath(const std::filesystem::path& run, int stage);  // final one
std::filesystem::path IntermediateCheckpointPath(const std::filesystem::path& run, int stage,
                                                 int64_t iteration);
// The newest intermediate checkpoint of a stage, or empty.
std::filesystem::path LatestIntermediateCheckpoint(const std::filesystem::path& run, int stage);
// Removes all but the newest `keep` intermediate checkpoints of a stage (keep = 0: removes none;
// keep < 0: removes all, as a fresh run of the stage does).
void PruneIntermediateCheckpoints(const std::filesystem::path& run, int stage, int keep);

// How a stage after the first runs its training loop: afresh or from a checkpoint.
struct StageRunOptions {
  std::filesystem::path resume;  // an intermediate checkpoint of the stage, or empty
  int64_t stop_after = -1;       // leave after this iteration's checkpoint, without outputs
  bool stopped_early(int64_t iterations) const {
    return stop_after >= 0 && stop_after < iterations;
  }
};

// The intermediate checkpoints of stage 2 or 3 (stageN.checkpoint_every, the newest
// stageN.keep_checkpoints kept), each with the stage's metadata and config; a fresh run (no
// resume) first removes those of an earlier run of the stage.
LoopCheckpoints StageLoopCheckpoints(const std::filesystem::path& run, int stage,
                                     const Config& config, const StageRunOptions& options);

}  // namespace sg
