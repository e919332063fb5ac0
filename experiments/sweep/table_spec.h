// An ablation table file (experiments/tables/NAME.yaml): a base config, overrides shared by every
// variant, the variants (each a name, its overrides and optionally the paper's numbers), the
// metrics shown and the plots drawn. `supergseg table` runs it; experiments/tables/README.md
// describes it.
//
//   title: Clustering approaches (paper appendix table, teatime)
//   base: default                 # configs/default.yaml, or a path beside this file
//   set: {stage3.method: learned}  # every variant
//   seeds: [0, 1, 2]              # default of --seeds
//   protocols: [lerf-ovs, semantic]  # the evaluations of each variant
//   metrics: [selection_miou, selection_macc]
//   per_run: [selection_miou]     # also given per seed and scene (default: the first metric)
//   variants:
//     - name: K-means
//       set: {stage2.clustering: kmeans}
//       paper: {selection_miou: 53.77, selection_macc: 67.80}
//   plots:
//     - {x: stage2.num_superg, y: selection_miou, file: miou_vs_s.png, variants: [S=250, S=1000]}
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace sg::sweep {

struct TableVariant {
  std::string name;
  std::vector<std::string> overrides;   // "key=value", in file order
  std::map<std::string, double> paper;  // metric -> the paper's number
};

struct TablePlot {
  std::string x;     // a config key whose value differs between the plotted variants
  std::string y;     // a metric of the table
  std::string file;  // PNG name in the table's output folder
  std::vector<std::string> variants;  // the plotted rows; empty: those whose `set` names x
  bool log_x = false;
};

struct TableSpec {
  std::filesystem::path file;
  std::string name;  // the file's stem
  std::string title, description, paper_source;
  std::filesystem::path base;
  std::vector<std::string> overrides;
  std::vector<int64_t> seeds{0};
  std::vector<std::string> protocols{"lerf-ovs", "semantic"};
  std::vector<std::string> metrics;
  std::vector<std::string> per_run;  // metrics table.md also lists per run (scene and seed)
  std::vector<TableVariant> variants;
  std::vector<TablePlot> plots;
};

// Reads and checks a table file: unknown keys, unknown metrics, duplicate variant names and
// overrides the config schema rejects are errors naming the file (and line or variant).
// `config_dir` resolves a bare base name ("default" -> config_dir/default.yaml).
TableSpec ReadTableSpec(const std::filesystem::path& file, const std::filesystem::path& config_dir);

}  // namespace sg::sweep
