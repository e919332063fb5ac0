// The closing files every stage and evaluation folder of a run has: metrics.json, a Markdown page
// and the config it ran with, written into the staging folder before it is committed.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "core/config/config.h"
#include "core/io/file.h"

namespace sg {

void CommitRunFolder(StagedDirectory* out, const nlohmann::json& metrics,
                     const std::string& markdown_name, const std::string& markdown,
                     const Config& config);

}  // namespace sg
