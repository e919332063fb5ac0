#include "experiments/sweep/table_report.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "core/config/config.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/json_file.h"
#include "experiments/pipeline/document.h"
#include "experiments/sweep/line_plot.h"

namespace fs = std::filesystem;

namespace sg::sweep {
namespace {

std::string Csv(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

MetricSummary Summarise(const std::vector<double>& values) {
  MetricSummary s;
  s.n = static_cast<int>(values.size());
  if (values.empty()) return s;
  for (double v : values) s.mean += v;
  s.mean /= s.n;
  if (s.n > 1) {
    double ss = 0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.stddev = std::sqrt(ss / (s.n - 1));
  }
  return s;
}

// The variant's resolved config (as the plan built it, without the per-seed keys).
Config VariantConfig(const TablePlan& plan, int v) {
  Config c = Config::FromFile(plan.spec.base);
  c.ApplyOverrides(plan.spec.overrides);
  c.ApplyOverrides(plan.spec.variants[v].overrides);
  c.ApplyOverrides(plan.options.overrides);
  return c;
}

// "A > B > C" in the metric's better-first order.
std::string Ranking(const std::vector<std::pair<std::string, double>>& rows,
                    bool higher_is_better) {
  std::vector<std::pair<std::string, double>> sorted = rows;
  std::stable_sort(sorted.begin(), sorted.end(), [&](const auto& a, const auto& b) {
    return higher_is_better ? a.second > b.second : a.second < b.second;
  });
  std::string out;
  for (size_t i = 0; i < sorted.size(); ++i) out += (i ? " > " : "") + sorted[i].first;
  return out;
}

// The train/test rules of the runs' scenes, as their evaluations recorded them (metrics.json
// "split" of every protocol).
std::set<std::string> SplitsOf(const fs::path& run) {
  std::set<std::string> splits;
  if (!fs::is_directory(run / "eval")) return splits;
  for (const auto& protocol : fs::directory_iterator(run / "eval")) {
    const fs::path file = protocol.path() / "metrics.json";
    if (!fs::exists(file)) continue;
    const nlohmann::json j = ReadJsonFile(file);
    if (j.contains("split") && j["split"].is_string()) splits.insert(j["split"].get<std::string>());
  }
  return splits;
}

// The table's per_run metrics, one table each: a row per variant, a column per scene and seed.
void WritePerRunTables(const TablePlan& plan, const std::vector<MetricDef>& metrics,
                       const std::vector<std::vector<std::optional<double>>>& per_run,
                       Document* md) {
  std::vector<std::pair<std::string, int64_t>> columns;  // in the plan's run order
  for (const TableRun& run : plan.runs)
    if (std::find(columns.begin(), columns.end(), std::pair{run.scene, run.seed}) == columns.end())
      columns.emplace_back(run.scene, run.seed);
  for (const std::string& name : plan.spec.per_run) {
    const size_t m = std::find(plan.spec.metrics.begin(), plan.spec.metrics.end(), name) -
                     plan.spec.metrics.begin();
    Document::Row header{"variant"};
    for (const auto& [scene, seed] : columns)
      header.push_back((plan.scene_names.size() > 1 ? scene + " " : std::string()) + "seed " +
                       std::to_string(seed));
    std::vector<Document::Row> rows(plan.spec.variants.size());
    for (size_t v = 0; v < rows.size(); ++v)
      rows[v].assign(columns.size() + 1, "–"), rows[v][0] = plan.spec.variants[v].name;
    for (size_t i = 0; i < plan.runs.size(); ++i) {
      const TableRun& run = plan.runs[i];
      const size_t c = std::find(columns.begin(), columns.end(), std::pair{run.scene, run.seed}) -
                       columns.begin();
      if (per_run[i][m]) rows[run.variant][c + 1] = Fixed(*per_run[i][m], metrics[m].decimals);
    }
    md->Heading("Per run: " + metrics[m].label).Table(header, rows);
  }
}

}  // namespace

TableResults WriteTableResults(const TablePlan& plan) {
  const TableSpec& spec = plan.spec;
  std::vector<MetricDef> metrics;
  for (const std::string& m : spec.metrics) metrics.push_back(ResolveMetric(m, spec.file.string()));
  const size_t V = spec.variants.size(), M = metrics.size();

  // Every run's numbers.
  std::vector<std::vector<std::vector<double>>> values(V, std::vector<std::vector<double>>(M));
  std::vector<std::vector<std::optional<double>>> per_run(plan.runs.size(),
                                                          std::vector<std::optional<double>>(M));
  std::ostringstream runs_csv;
  runs_csv << "scene,seed,variant,metric,value,run\n";
  std::set<std::string> splits;
  for (size_t i = 0; i < plan.runs.size(); ++i) {
    const TableRun& run = plan.runs[i];
    const RunFolders folders = FoldersOf(plan, run);
    for (const std::string& split : SplitsOf(folders.run)) splits.insert(split);
    for (size_t m = 0; m < M; ++m) {
      const std::optional<double> value = ReadMetric(metrics[m], folders);
      if (!value) continue;
      per_run[i][m] = value;
      values[run.variant][m].push_back(*value);
      runs_csv << Csv(run.scene) << "," << run.seed << "," << Csv(spec.variants[run.variant].name)
               << "," << metrics[m].name << "," << std::setprecision(10) << *value << ","
               << Csv(fs::relative(folders.run, plan.options.out).string()) << "\n";
    }
  }
  TableResults results;
  results.summary.assign(V, std::vector<MetricSummary>(M));
  std::vector<bool> has_paper(M, false);
  for (size_t v = 0; v < V; ++v)
    for (size_t m = 0; m < M; ++m) {
      results.summary[v][m] = Summarise(values[v][m]);
      const auto p = spec.variants[v].paper.find(metrics[m].name);
      if (p != spec.variants[v].paper.end()) {
        results.summary[v][m].paper = p->second;
        has_paper[m] = true;
      }
    }

  // Orderings: ours against the paper's, over the variants the paper reports.
  for (size_t m = 0; m < M; ++m) {
    std::vector<std::pair<std::string, double>> ours, paper;
    for (size_t v = 0; v < V; ++v)
      if (results.summary[v][m].paper && results.summary[v][m].n > 0) {
        ours.emplace_back(spec.variants[v].name, results.summary[v][m].mean);
        paper.emplace_back(spec.variants[v].name, *results.summary[v][m].paper);
      }
    if (ours.size() < 2) continue;
    const std::string a = Ranking(ours, metrics[m].higher_is_better),
                      b = Ranking(paper, metrics[m].higher_is_better);
    results.ordering_notes.push_back(
        a == b ? metrics[m].label + ": same ordering as the paper's (" + a + ")."
               : metrics[m].label + ": ordering differs from the paper's: here " + a + "; paper " +
                     b + ".");
  }

  // table.md and table.csv.
  std::ostringstream csv;
  std::string seeds;
  for (int64_t s : plan.options.seeds) seeds += (seeds.empty() ? "" : ", ") + std::to_string(s);
  std::string scenes;
  for (const std::string& s : plan.scene_names) scenes += (scenes.empty() ? "" : ", ") + s;
  Document md(spec.title.empty() ? spec.name : spec.title);
  if (!spec.description.empty()) md.Text(spec.description);
  const size_t runs_per_variant = plan.scene_names.size() * plan.options.seeds.size();
  md.Text("Scenes: " + scenes + "; seeds: " + seeds + ". " +
          (runs_per_variant > 1
               ? "Mean ± standard deviation over " + std::to_string(runs_per_variant) + " runs."
               : "One run.") +
          (spec.paper_source.empty() ? "" : " Paper numbers: " + spec.paper_source + "."));
  if (!splits.empty()) {
    std::string list;
    for (const std::string& split : splits) list += (list.empty() ? "" : "; ") + split;
    md.Text("Split: " + list + ".");
  }
  Document::Row header{"variant"};
  csv << "variant";
  for (size_t m = 0; m < M; ++m) {
    header.push_back(metrics[m].label);
    if (has_paper[m]) header.push_back("paper");
    csv << "," << metrics[m].name << "_mean," << metrics[m].name << "_std," << metrics[m].name
        << "_n," << metrics[m].name << "_paper";
  }
  csv << "\n";
  std::vector<Document::Row> rows;
  for (size_t v = 0; v < V; ++v) {
    Document::Row row{spec.variants[v].name};
    csv << Csv(spec.variants[v].name);
    for (size_t m = 0; m < M; ++m) {
      const MetricSummary& s = results.summary[v][m];
      const int d = metrics[m].decimals;
      row.push_back(s.n == 0 ? std::string("–")
                             : Fixed(s.mean, d) + (s.n > 1 ? " ± " + Fixed(s.stddev, d) : ""));
      if (has_paper[m]) row.push_back(s.paper ? Fixed(*s.paper, 2) : std::string(""));
      csv << "," << (s.n ? Fixed(s.mean, 6) : "") << "," << (s.n ? Fixed(s.stddev, 6) : "") << ","
          << s.n << "," << (s.paper ? Fixed(*s.paper, 6) : "");
    }
    rows.push_back(std::move(row));
    csv << "\n";
  }
  md.Table(header, rows);
  std::vector<std::string> missing;
  for (const TableRun& run : plan.runs)
    if (!fs::exists(FoldersOf(plan, run).run / "step.json"))
      missing.push_back(run.scene + " seed " + std::to_string(run.seed) + " " +
                        spec.variants[run.variant].name);
  if (!missing.empty()) {
    std::string line = "**" + std::to_string(missing.size()) + " of " +
                       std::to_string(plan.runs.size()) +
                       " runs have not finished** (rerun the table with `--resume`):";
    for (const std::string& m : missing) line += " " + m + ";";
    md.Text(line);
  }
  if (!results.ordering_notes.empty()) md.List(results.ordering_notes);
  if (runs_per_variant > 1) WritePerRunTables(plan, metrics, per_run, &md);
  std::vector<Document::Row> variants;
  for (const TableVariant& v : spec.variants) {
    std::string sets;
    for (const std::string& kv : v.overrides) sets += (sets.empty() ? "`" : ", `") + kv + "`";
    variants.push_back({v.name, sets.empty() ? "(base)" : sets});
  }
  md.Heading("Variants").Table({"variant", "overrides"}, variants);
  std::string base =
      "Base config `" + fs::relative(spec.base, spec.file.parent_path()).string() + "`";
  if (!spec.overrides.empty()) {
    base += ", with";
    for (const std::string& kv : spec.overrides) base += " `" + kv + "`";
  }
  if (!plan.options.overrides.empty()) {
    base += "; command line:";
    for (const std::string& kv : plan.options.overrides) base += " `" + kv + "`";
  }
  md.Text(base + ". Every run's numbers: `runs.csv`, with its folder.");

  // Plots.
  for (const TablePlot& p : spec.plots) {
    const size_t m =
        std::find(spec.metrics.begin(), spec.metrics.end(), p.y) - spec.metrics.begin();
    PlotSeries ours{"ours", {}, {}, {}, cv::Scalar(31, 119, 180)},
        paper{"paper", {}, {}, {}, cv::Scalar(255, 127, 14)};
    for (size_t v = 0; v < V; ++v) {
      const TableVariant& variant = spec.variants[v];
      const bool listed =
          p.variants.empty()
              ? std::any_of(variant.overrides.begin(), variant.overrides.end(),
                            [&](const std::string& kv) { return kv.rfind(p.x + "=", 0) == 0; })
              : std::find(p.variants.begin(), p.variants.end(), variant.name) != p.variants.end();
      if (!listed) continue;
      const double x = VariantConfig(plan, static_cast<int>(v)).GetDouble(p.x);
      const MetricSummary& s = results.summary[v][m];
      if (s.n > 0) {
        ours.x.push_back(x);
        ours.y.push_back(s.mean);
        ours.error.push_back(s.stddev);
      }
      if (s.paper) {
        paper.x.push_back(x);
        paper.y.push_back(*s.paper);
      }
    }
    std::vector<PlotSeries> series{ours};
    if (!paper.x.empty()) series.push_back(paper);
    WritePng(plan.options.out / p.file, DrawLinePlot(metrics[m].label + " against " + p.x, p.x,
                                                     metrics[m].label, series, p.log_x));
    md.Images({{p.file, metrics[m].label + " against " + p.x}});
  }
  results.markdown = md.ToMarkdown();
  WriteFileAtomic(plan.options.out / "table.md", results.markdown);
  WriteFileAtomic(plan.options.out / "table.csv", csv.str());
  WriteFileAtomic(plan.options.out / "runs.csv", runs_csv.str());
  return results;
}

}  // namespace sg::sweep
