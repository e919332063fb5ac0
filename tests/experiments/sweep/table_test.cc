// Ablation tables: reading table files, planning shared steps, and a tiny table run end to end
// through `supergseg table`, interrupted and resumed.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/io/file.h"
#include "experiments/sweep/table_plan.h"
#include "experiments/sweep/table_spec.h"
#include "tests/cli_runner.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

const fs::path kConfigs = testing::SourceDir() / "experiments" / "configs";

fs::path WriteTable(const fs::path& dir, const std::string& name, const std::string& body) {
  fs::create_directories(dir);
  const fs::path file = dir / (name + ".yaml");
  std::ofstream(file) << body;
  return file;
}

// Two variants that share stages 1 and 2 and differ in stage 3, and one with another S.
const char kTinyTable[] = R"(title: tiny
base: default
set: {synth.preset: tiny, stage1.iterations: 30, stage2.iterations: 10, stage2.num_superg: 30,
      stage3.iterations: 20, stage3.init_iterations: 5}
metrics: [selection_miou, semantic_miou, stage3_seconds, stage3_peak_mb, superg, "stage3/metrics.json:loss"]
variants:
  - name: registration
    set: {stage3.method: registration}
    paper: {selection_miou: 50}
  - name: learned
    paper: {selection_miou: 40}
  - name: S=20
    set: {stage2.num_superg: 20, stage3.method: registration}
plots:
  - {x: stage2.num_superg, y: selection_miou, variants: [registration, S=20]}
)";

TEST(TableSpec, ReadsVariantsMetricsAndPaperNumbers) {
  const fs::path dir = testing::MakeTempDir("table-spec");
  const sweep::TableSpec spec = sweep::ReadTableSpec(WriteTable(dir, "tiny", kTinyTable), kConfigs);
  EXPECT_EQ(spec.name, "tiny");
  EXPECT_EQ(spec.base, kConfigs / "default.yaml");
  ASSERT_EQ(spec.variants.size(), 3u);
  EXPECT_EQ(spec.variants[0].overrides, std::vector<std::string>{"stage3.method=registration"});
  EXPECT_EQ(spec.variants[1].paper.at("selection_miou"), 40);
  EXPECT_EQ(spec.seeds, std::vector<int64_t>{0});
  EXPECT_EQ(spec.per_run, std::vector<std::string>{"selection_miou"});  // the first metric
  ASSERT_EQ(spec.plots.size(), 1u);
  EXPECT_EQ(spec.plots[0].file, "selection_miou_vs_stage2.num_superg.png");
  fs::remove_all(dir);
}

TEST(TableSpec, BadFilesNameTheFileAndWhatIsWrong) {
  const fs::path dir = testing::MakeTempDir("table-bad");
  auto read = [&](const std::string& body) {
    sweep::ReadTableSpec(WriteTable(dir, "bad", body), kConfigs);
  };
  const std::string variants = "variants:\n  - name: a\n";
  testing::ExpectError([&] { read("metrics: [selection_miou]\nvariant:\n  - name: a\n"); },
                       "bad.yaml:2", "variant", "variants");
  testing::ExpectError([&] { read("metrics: [mIoU]\n" + variants); }, "bad.yaml",
                       "unknown metric 'mIoU'", "selection_miou");
  testing::ExpectError(
      [&] {
        read("metrics: [superg]\nvariants:\n  - name: a\n    set: {stage2.num_superg: abc}\n");
      },
      "bad.yaml:4", "variant 'a'", "stage2.num_superg");
  testing::ExpectError([&] { read("metrics: [superg]\nvariants:\n  - name: a\n  - name: a\n"); },
                       "appears twice");
  testing::ExpectError(
      [&] { read("metrics: [superg]\nvariants:\n  - name: a\n    paper: {selection_miou: 3}\n"); },
      "selection_miou", "not among the table's metrics");
  testing::ExpectError([&] { read("base: nope\nmetrics: [superg]\n" + variants); }, "nope.yaml",
                       "not found");
  testing::ExpectError([&] { read("metrics: [superg]\nvariants: []\n"); }, "variants", "empty");
  testing::ExpectError([&] { read("metrics: [superg]\nper_run: [selection_miou]\n" + variants); },
                       "bad.yaml:2", "per_run", "not among the table's metrics");
  testing::ExpectError(
      [&] { read("metrics: [superg]\n" + variants + "plots:\n  - {x: stage2.s, y: superg}\n"); },
      "unknown config key 'stage2.s'");
  testing::ExpectError([&] { sweep::ReadTableSpec(dir / "missing.yaml", kConfigs); },
                       "missing.yaml", "not found");
  fs::remove_all(dir);
}

TEST(TablePlan, SharesTheStagesVariantsAgreeOn) {
  const fs::path dir = testing::MakeTempDir("table-plan");
  const sweep::TableSpec spec = sweep::ReadTableSpec(WriteTable(dir, "tiny", kTinyTable), kConfigs);
  sweep::TableOptions options;
  options.out = dir / "out";
  options.seeds = {0, 1};
  const sweep::TablePlan plan = sweep::MakeTablePlan(spec, options);
  ASSERT_EQ(plan.runs.size(), 6u);
  // Per seed: one stage 1, stage 2 for S = 30 and S = 20, and stage 3 + eval per variant.
  EXPECT_EQ(plan.steps.size(), 2u * (1 + 2 + 3 + 3));
  const sweep::TableRun &reg = plan.runs[0], &learned = plan.runs[1], &other_s = plan.runs[2];
  EXPECT_EQ(reg.steps[0], learned.steps[0]);
  EXPECT_EQ(reg.steps[1], learned.steps[1]);
  EXPECT_NE(reg.steps[2], learned.steps[2]);
  EXPECT_EQ(reg.steps[0], other_s.steps[0]);
  EXPECT_NE(reg.steps[1], other_s.steps[1]);
  EXPECT_NE(plan.runs[3].steps[0], reg.steps[0]);  // another seed trains its own stage 1
  // Commands carry the keys that differ from the base config, the seeds included.
  const std::vector<std::string>& stage1 = plan.steps[plan.runs[3].steps[0]].commands[0];
  EXPECT_NE(std::find(stage1.begin(), stage1.end(), "synth.seed=1"), stage1.end());
  EXPECT_EQ(std::find(stage1.begin(), stage1.end(), "stage3.method=registration"), stage1.end());
  // The same table plans the same step names.
  EXPECT_EQ(sweep::MakeTablePlan(spec, options).steps[5].id, plan.steps[5].id);
  fs::remove_all(dir);
}

using testing::CliResult;
using testing::RunCli;

int CountLines(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

// Cells of a CSV without quoted commas (the table's variant names have none).
std::vector<std::vector<std::string>> CsvCells(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    rows.emplace_back();
    std::istringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) rows.back().push_back(cell);
    if (!line.empty() && line.back() == ',') rows.back().push_back("");
  }
  return rows;
}

// Every cell of `actual` equals the one of `expected`, named by its row's variant and its
// column's header; and every metric has a mean, so that the comparison covers numbers.
void ExpectSameCells(const std::string& actual, const std::string& expected) {
  const auto a = CsvCells(actual), e = CsvCells(expected);
  ASSERT_EQ(a.size(), e.size()) << actual;
  ASSERT_GE(e.size(), 2u);
  int means = 0;
  for (size_t r = 0; r < e.size(); ++r) {
    ASSERT_EQ(a[r].size(), e[r].size()) << "row " << r;
    for (size_t c = 0; c < e[r].size(); ++c) {
      EXPECT_EQ(a[r][c], e[r][c]) << e[r][0] << ", " << e[0][c];
      const std::string& column = e[0][c];
      if (r > 0 && column.size() > 5 && column.compare(column.size() - 5, 5, "_mean") == 0) {
        EXPECT_FALSE(e[r][c].empty()) << e[r][0] << ", " << column;
        ++means;
      }
    }
  }
  EXPECT_GT(means, 0);
}

TEST(TableCommand, RunsATinyTableAndResumesIt) {
  const fs::path dir = testing::MakeTempDir("table-run");
  const fs::path file = WriteTable(dir, "tiny", kTinyTable), out = dir / "out";
  const std::string command = "table '" + file.string() + "' --out '" + out.string() + "'";
  const CliResult r = RunCli(command, dir);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("9 steps"), std::string::npos) << r.out;

  const std::string md = ReadFileBytes(out / "table.md");
  for (const char* s :
       {"| registration |", "| learned |", "| S=20 |", "3D selection mIoU", "| paper |", "ordering",
        "selection_miou_vs_stage2.num_superg.png", "Split: the split file split.json."})
    EXPECT_NE(md.find(s), std::string::npos) << s << " not in\n" << md;
  const std::string csv = ReadFileBytes(out / "table.csv");
  EXPECT_EQ(CountLines(csv), 4);
  EXPECT_NE(csv.find("selection_miou_mean"), std::string::npos);
  EXPECT_EQ(CountLines(ReadFileBytes(out / "runs.csv")),
            1 + 3 * 6);  // every metric of every run was found
  EXPECT_GT(fs::file_size(out / "selection_miou_vs_stage2.num_superg.png"), 1000u);
  const fs::path first_step =
      nlohmann::json::parse(ReadFileBytes(out / "plan.json"))["steps"][0]["dir"].get<std::string>();
  EXPECT_EQ(first_step.parent_path().parent_path(),
            dir / "steps");  // shared by the tables beside this one
  const nlohmann::json step = nlohmann::json::parse(ReadFileBytes(first_step / "step.json"));
  EXPECT_GT(step["max_rss_mb"].get<double>(), 10.0);

  // Running it again needs --resume; an interrupted step (no step.json) is redone, and the
  // finished ones are not.
  const CliResult again = RunCli(command, dir);
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.err.find("--resume"), std::string::npos) << again.err;
  const nlohmann::json plan = nlohmann::json::parse(ReadFileBytes(out / "plan.json"));
  // The last step is an evaluation, whose time is not among the table's metrics: redone, every
  // value of the table must come out the same.
  ASSERT_EQ(plan["steps"].back()["id"].get<std::string>().rfind("eval-", 0), 0u);
  const fs::path last = plan["steps"].back()["dir"].get<std::string>();
  fs::remove(last / "step.json");
  const auto stamp =
      fs::last_write_time(fs::path(plan["steps"][0]["dir"].get<std::string>()) / "step.json");
  const CliResult resumed = RunCli(command + " --resume", dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("8 of 9 steps already done"), std::string::npos) << resumed.out;
  EXPECT_EQ(fs::last_write_time(fs::path(plan["steps"][0]["dir"].get<std::string>()) / "step.json"),
            stamp);
  ExpectSameCells(ReadFileBytes(out / "table.csv"), csv);  // deterministic numbers

  // Over two seeds, of which only seed 0 has run, table.md also gives the first metric per seed.
  const CliResult merged = RunCli(command + " --seeds 0,1 --merge", dir);
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  const std::string per_seed = ReadFileBytes(out / "table.md");
  const size_t at = per_seed.find("## Per run: 3D selection mIoU");
  ASSERT_NE(at, std::string::npos) << per_seed;
  EXPECT_NE(per_seed.find("| variant | seed 0 | seed 1 |", at), std::string::npos) << per_seed;
  const size_t row = per_seed.find("| registration | ", at);
  ASSERT_NE(row, std::string::npos) << per_seed;
  const std::string line = per_seed.substr(row, per_seed.find('\n', row) - row);
  EXPECT_NE(line.find(" | – |"), std::string::npos) << line;  // seed 1 has not run
  EXPECT_NE(line.find_first_of("0123456789"), std::string::npos) << line;
  EXPECT_NE(per_seed.find("have not finished"), std::string::npos);
  fs::remove_all(dir);
}

TEST(TableCommand, BadInputFailsBeforeWritingAnything) {
  const fs::path dir = testing::MakeTempDir("table-cli-bad");
  const fs::path file = WriteTable(dir, "tiny", kTinyTable), out = dir / "out";
  const std::string table = "table '" + file.string() + "' --out '" + out.string() + "'";
  for (const auto& [args, fragment] : std::vector<std::pair<std::string, std::string>>{
           {"table", "one table file"},
           {"table '" + (dir / "none.yaml").string() + "'", "none.yaml"},
           {table + " --seeds 1,x", "--seeds"},
           {table + " --set stage2.num_superg=-3", "stage2.num_superg"},
           {table + " --scenes '" + (dir / "nowhere").string() + "'", "nowhere"},
           {table + " --resume --overwrite", "--resume"}}) {
    const CliResult r = RunCli(args, dir);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << args << ": " << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
  const CliResult dry = RunCli(table + " --dry-run", dir);
  EXPECT_EQ(dry.exit_code, 0) << dry.err;
  EXPECT_NE(dry.out.find("supergseg train --stage 1"), std::string::npos);
  EXPECT_FALSE(fs::exists(out));
  // A Slurm dry run prints the scripts and the sbatch lines that would submit them, each array
  // after the one before and the merge after the last, and submits nothing.
  const CliResult slurm = RunCli(table + " --backend slurm --dry-run", dir);
  EXPECT_EQ(slurm.exit_code, 0) << slurm.err;
  const std::string slurm_dir = "'" + (out / "slurm").string();
  std::vector<std::string> lines;
  for (size_t at = slurm.out.find("=$(sbatch"); at != std::string::npos;
       at = slurm.out.find("=$(sbatch", at + 1)) {
    const size_t begin = slurm.out.rfind('\n', at) + 1;
    lines.push_back(slurm.out.substr(begin, slurm.out.find('\n', at) - begin));
  }
  EXPECT_EQ(lines, (std::vector<std::string>{
                       "stage1=$(sbatch --parsable " + slurm_dir + "/stage1.sbatch')",
                       "stage2=$(sbatch --parsable --dependency=afterok:$stage1 " + slurm_dir +
                           "/stage2.sbatch')",
                       "stage3=$(sbatch --parsable --dependency=afterok:$stage2 " + slurm_dir +
                           "/stage3.sbatch')",
                       "eval=$(sbatch --parsable --dependency=afterok:$stage3 " + slurm_dir +
                           "/eval.sbatch')",
                       "merge=$(sbatch --parsable --dependency=afterany:$eval " + slurm_dir +
                           "/merge.sbatch')"}))
      << slurm.out;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sg
