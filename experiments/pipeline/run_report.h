// The report of a run folder, RUN/report.md and a self-contained RUN/report.html (images embedded):
// the headline numbers of every stage and evaluation found, stage-1 renders, SuperG, instance and
// part pictures, the language field, query overlays, and the per-query and per-class tables. It
// reads only what the stages wrote, so it works on any run: the demo's, one made stage by stage
// with `supergseg train`, or a table's.
#pragma once

#include <filesystem>
#include <string>

namespace sg {

struct RunReportOptions {
  int views = 3;     // test views shown per picture kind
  std::string name;  // the run's name in the title; empty: the folder's name
};

// Writes report.md and report.html into `run` (atomically); returns the number of images shown.
int WriteRunReport(const std::filesystem::path& run, const RunReportOptions& options = {});

}  // namespace sg
