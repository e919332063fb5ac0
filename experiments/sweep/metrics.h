// The numbers a table can show. Built-in names cover what the paper's tables report; any other
// number a run writes is named "FILE:KEY" (a metrics JSON under the run folder and a dotted key,
// list elements by index), e.g. "stage3/metrics.json:loss".
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace sg::sweep {

enum class TableStage { kStage1 = 0, kStage2 = 1, kStage3 = 2, kEval = 3 };
constexpr int kTableStages = 4;
const char* TableStageName(TableStage stage);  // "stage1", "stage2", "stage3", "eval"

struct MetricDef {
  std::string name, label;
  std::string file, key;  // a JSON under the run folder and its dotted key; or file "step:<stage>"
  double scale = 1;       // e.g. 100 for percentages
  int decimals = 2;
  bool higher_is_better = true;
};

const std::vector<MetricDef>& BuiltinMetrics();
// A built-in metric or a "FILE:KEY" one; unknown names are an error naming `where`.
MetricDef ResolveMetric(const std::string& name, const std::string& where);

// Where one run's outputs are: its evaluation folder (which links every earlier stage's
// outputs) and the folder of each step, for the step records (step.json: seconds, peak memory).
struct RunFolders {
  std::filesystem::path run;
  std::filesystem::path steps[kTableStages];
};
// The metric of one run, or nothing when the run did not write it.
std::optional<double> ReadMetric(const MetricDef& metric, const RunFolders& folders);

}  // namespace sg::sweep
