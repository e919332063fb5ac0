// The config of a command: a file (or the default one), then --set overrides, with every plugin
// name checked against its registry.
#pragma once

#include <filesystem>
#include <string>

#include "core/config/config.h"
#include "core/dataset.h"
#include "core/model/superg_set.h"
#include "experiments/cli/command.h"

namespace sg::cli {

Config LoadRunConfig(const Invocation& invocation);
// The command line as typed (names a run's writer in its FolderLock).
std::string CommandLine();
void ValidatePluginNames(const Config& config);

// A trained run's saved config (RUN/config.yaml, then --set overrides) and its scene, for the
// commands that read a run (click, query, eval).
struct RunScene {
  Config config;
  Dataset dataset;
};
RunScene LoadRunScene(const std::filesystem::path& run, const Invocation& invocation);

// --tau-ins / --tau-hier: regroups the SuperG graph with other thresholds (checkpoint 2 holds the
// graph's inputs, so no stage reruns); without them the stage-2 groups stay. Prints what changed.
void RegroupFromFlags(const Config& config, SuperGSet* superg);

}  // namespace sg::cli
