#include "experiments/pipeline/run_outputs.h"

namespace sg {

void CommitRunFolder(StagedDirectory* out, const nlohmann::json& metrics,
                     const std::string& markdown_name, const std::string& markdown,
                     const Config& config) {
  WriteFileAtomic(out->path() / "metrics.json", metrics.dump(2) + "\n");
  WriteFileAtomic(out->path() / markdown_name, markdown);
  config.Save(out->path() / "config.yaml");
  out->Commit();
}

}  // namespace sg
