#include "experiments/pipeline/run_folder.h"

namespace fs = std::filesystem;

namespace sg {

StageFolder::StageFolder(fs::path final_path) : staged_(std::move(final_path), true) {}

fs::path StageFolder::Preview(const View& view) const {
  return path() / "previews" / (view.FileStem() + ".png");
}

void StageFolder::Commit(const nlohmann::json& metrics, const Document& page,
                         const std::string& page_name, const Config& config) {
  WriteFileAtomic(path() / "metrics.json", metrics.dump(2) + "\n");
  WriteFileAtomic(path() / page_name, page.ToMarkdown());
  config.Save(path() / "config.yaml");
  staged_.Commit();
}

CheckpointInfo StageCheckpointInfo(int stage, int64_t iteration, const Config& config) {
  CheckpointInfo info;
  info.stage = stage;
  info.iteration = iteration;
  info.metadata["config"] = config.ToYaml();
  return info;
}

fs::path CheckpointPath(const fs::path& run, int stage) {
  return run / "checkpoints" / ("stage" + std::to_string(stage) + ".ckpt");
}

}  // namespace sg
