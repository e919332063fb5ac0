#include "experiments/cli/run_config.h"

#include <gflags/gflags.h>

#include <filesystem>

#include "clustering/clustering_method.h"
#include "core/error.h"
#include "experiments/cli/flags.h"
#include "experiments/language/language_method.h"
#include "losses/plugins/loss_registry.h"

namespace sg::cli {

Config LoadRunConfig(const Invocation& invocation) {
  const std::filesystem::path path =
      FLAGS_config.empty() ? std::filesystem::path(SG_DEFAULT_CONFIG_DIR) / "default.yaml"
                           : std::filesystem::path(FLAGS_config);
  Config config = Config::FromFile(path);
  config.ApplyOverrides(invocation.overrides);
  ValidatePluginNames(config);
  return config;
}

std::string CommandLine() { return "supergseg " + std::string(gflags::GetArgv()); }

void ValidatePluginNames(const Config& config) {
  for (const std::string& loss : config.GetStringList("stage1.losses"))
    Losses().Get(loss, "config key stage1.losses");
  ClusteringMethods().Get(config.GetString("stage2.clustering"), "config key stage2.clustering");
  LanguageMethods().Get(config.GetString("stage3.method"), "config key stage3.method");
}

RunScene LoadRunScene(const std::filesystem::path& run, const Invocation& invocation) {
  const std::filesystem::path saved = run / "config.yaml";
  if (!std::filesystem::exists(saved)) throw Error(saved, "missing: not a run folder");
  RunScene r;
  r.config = Config::FromFile(saved);
  r.config.ApplyOverrides(invocation.overrides);
  ValidatePluginNames(r.config);
  const std::string path = r.config.GetString("scene.path");
  r.dataset = LoadDataset(path.empty() ? run / "scene" : std::filesystem::path(path),
                          DatasetOptions::FromConfig(r.config));
  return r;
}

}  // namespace sg::cli
