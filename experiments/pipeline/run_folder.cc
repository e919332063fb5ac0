#include "experiments/pipeline/run_folder.h"

#include <algorithm>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace sg {
namespace {

// The intermediate checkpoints of a stage, oldest first (zero-padded iterations sort by name).
std::vector<fs::path> IntermediateCheckpoints(const fs::path& run, int stage) {
  std::vector<fs::path> found;
  if (!fs::is_directory(run / "checkpoints")) return found;
  const std::string prefix = "stage" + std::to_string(stage) + "_";
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && e.path().extension() == ".ckpt") found.push_back(e.path());
  }
  std::sort(found.begin(), found.end());
  return found;
}

}  // namespace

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

namespace sg {

fs::path IntermediateCheckpointPath(const fs::path& run, int stage, int64_t iteration) {
  std::ostringstream name;
  name << "stage" << stage << "_" << std::setw(8) << std::setfill('0') << iteration << ".ckpt";
  return run / "checkpoints" / name.str();
}

fs::path LatestIntermediateCheckpoint(const fs::path& run, int stage) {
  const std::vector<fs::path> found = IntermediateCheckpoints(run, stage);
  return found.empty() ? fs::path() : found.back();
}

void PruneIntermediateCheckpoints(const fs::path& run, int stage, int keep) {
  if (keep == 0) return;
  const std::vector<fs::path> found = IntermediateCheckpoints(run, stage);
  const size_t kept = keep < 0 ? 0 : static_cast<size_t>(keep);
  for (size_t i = 0; i + kept < found.size(); ++i) fs::remove(found[i]);
}

LoopCheckpoints StageLoopCheckpoints(const fs::path& run, int stage, const Config& config,
                                     const StageRunOptions& options) {
  const std::string prefix = "stage" + std::to_string(stage) + ".";
  LoopCheckpoints c;
  c.every = static_cast<int>(config.GetInt(prefix + "checkpoint_every"));
  c.resume = options.resume;
  c.stop_after = options.stop_after;
  if (!c.resuming()) PruneIntermediateCheckpoints(run, stage, -1);
  const int keep = static_cast<int>(config.GetInt(prefix + "keep_checkpoints"));
  c.write = [run, stage, keep, config](int64_t it, const std::map<std::string, std::string>& meta,
                                       const ParameterStore& store) {
    CheckpointInfo info = StageCheckpointInfo(stage, it, config);
    info.metadata.insert(meta.begin(), meta.end());
    const fs::path path = IntermediateCheckpointPath(run, stage, it);
    fs::create_directories(path.parent_path());
    WriteCheckpoint(path, info, store);
    PruneIntermediateCheckpoints(run, stage, keep);
    std::cerr << "stage " << stage << ": checkpoint " << path.filename().string() << " ("
              << std::fixed << std::setprecision(1)
              << static_cast<double>(fs::file_size(path)) / 1e6 << " MB)\n";
  };
  return c;
}

}  // namespace sg
