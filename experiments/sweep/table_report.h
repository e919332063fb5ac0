// The results of a finished table: every run's metrics (runs.csv), their mean and standard
// deviation per variant over scenes and seeds beside the paper's numbers (table.md, table.csv),
// where our ordering of the variants differs from the paper's, and the plots (PNG).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "experiments/sweep/table_plan.h"

namespace sg::sweep {

struct MetricSummary {
  int n = 0;
  double mean = 0, stddev = 0;  // sample standard deviation (0 for a single run)
  std::optional<double> paper;
};

struct TableResults {
  std::vector<std::vector<MetricSummary>> summary;  // [variant][metric]
  std::vector<std::string> ordering_notes;  // one line per metric whose ordering was compared
  std::string markdown;
};

// Reads the runs' metrics and writes table.md, table.csv, runs.csv and the plots into the
// table's output folder.
TableResults WriteTableResults(const TablePlan& plan);

}  // namespace sg::sweep
