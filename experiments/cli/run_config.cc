#include "experiments/cli/run_config.h"

#include <gflags/gflags.h>

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <tuple>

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

void RegroupFromFlags(const Config& config, SuperGSet* superg) {
  if (!FlagGiven("tau_ins") && !FlagGiven("tau_hier")) return;
  GroupingOptions o = GroupingOptions::FromConfig(config);
  for (const auto& [name, flag, value, tau] :
       {std::tuple{"tau_ins", "--tau-ins", FLAGS_tau_ins, &o.tau_ins},
        std::tuple{"tau_hier", "--tau-hier", FLAGS_tau_hier, &o.tau_hier}}) {
    if (!FlagGiven(name)) continue;
    if (!(value >= -1 && value <= 1))
      throw Error(flag, "a cosine in [-1, 1], got " + std::to_string(value));
    *tau = value;
  }
  const int instances = superg->num_instances, parts = superg->num_parts;
  const auto start = std::chrono::steady_clock::now();
  GroupSuperGs(superg, o);
  const double ms =
      1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << std::fixed << std::setprecision(2) << "regrouped at tau_Ins " << o.tau_ins
            << ", tau_Hier " << o.tau_hier << ": " << instances << " -> " << superg->num_instances
            << " instances, " << parts << " -> " << superg->num_parts << " parts in "
            << std::setprecision(1) << ms << " ms\n";
}

}  // namespace sg::cli
