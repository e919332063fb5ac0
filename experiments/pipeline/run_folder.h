// The outputs of a run folder, written the same way by every stage, `fit-gaussians` and `eval`:
//
//   RUN/config.yaml              the run's base config (stage 1, fit-gaussians)
//   RUN/checkpoints/stageN.ckpt  checkpoints (StageCheckpointInfo: stage, iteration, config)
//   RUN/<folder>/                stage1/, stage2/, stage3/, eval/<protocol>/: metrics.json, a
//                                Markdown page, config.yaml (the config it ran with), previews/
//
// Each <folder> is written into a staging folder and appears complete or not at all (Commit).
// While a command writes a run it holds the run's FolderLock (core/io/folder_lock.h).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/config/config.h"
#include "core/io/checkpoint.h"
#include "core/io/file.h"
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

}  // namespace sg
