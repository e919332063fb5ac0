// A table expanded into steps: for every (scene, seed, variant), stage 1, stage 2, stage 3 and the
// evaluations, each a `supergseg` command in its own folder. A step is named by a hash of the
// config keys it depends on (its stage's sections and the earlier stages'), so variants (and
// tables) that agree up to a stage share that stage's step and it runs once. A later step's folder
// starts as links to its parent's outputs (checkpoints hard-linked, folders symlinked, config
// copied).
//
// The plan is what every backend executes: the local one runs the steps in order; a cluster one
// submits them with their dependencies.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "experiments/sweep/metrics.h"
#include "experiments/sweep/table_spec.h"

namespace sg::sweep {

struct TableOptions {
  std::filesystem::path out;  // the table's output folder
  // Where the steps live; empty: `steps` beside the table's folder, so that the tables under
  // one folder (runs/tables/) share every step they agree on, e.g. the default stage 1.
  std::filesystem::path steps_dir;
  std::vector<std::filesystem::path> scenes;  // real scene folders; empty: the config's scene
  std::vector<int64_t> seeds;                 // empty: the table's
  std::vector<std::string> overrides;         // --set, applied after the table's and the variant's
};

struct TableStep {
  std::string id;  // e.g. "stage2-1a2b3c4d"
  TableStage stage = TableStage::kStage1;
  std::filesystem::path dir;
  int parent = -1;                                 // the step whose outputs this one starts from
  std::vector<std::vector<std::string>> commands;  // supergseg arguments, run in order
  std::string label;                               // scene, seed and the first variant using it
};

struct TableRun {
  std::string scene;
  int64_t seed = 0;
  int variant = 0;
  int steps[kTableStages] = {-1, -1, -1, -1};
};

struct TablePlan {
  TableSpec spec;
  TableOptions options;
  std::vector<TableStep> steps;  // parents before children
  std::vector<TableRun> runs;    // scene-major, then seed, then variant
  std::vector<std::string> scene_names;
};

TablePlan MakeTablePlan(const TableSpec& spec, const TableOptions& options);
RunFolders FoldersOf(const TablePlan& plan, const TableRun& run);

// The config sections each stage depends on, cumulatively with the earlier stages'. Stage 2
// includes query.*, whose graph settings it uses for the instance and part grouping.
const std::vector<std::string>& StageSections(TableStage stage);

}  // namespace sg::sweep
