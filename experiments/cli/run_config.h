// The config of a command: a file (or the default one), then --set overrides, with every plugin
// name checked against its registry.
#pragma once

#include "core/config/config.h"
#include "experiments/cli/command.h"

namespace sg::cli {

Config LoadRunConfig(const Invocation& invocation);
void ValidatePluginNames(const Config& config);

}  // namespace sg::cli
