// `supergseg table FILE`: runs an ablation table (experiments/tables/*.yaml) and writes its
// Markdown/CSV tables and plots. Stages shared by several variants run once; --resume continues
// an interrupted table from the steps it had finished.
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/sweep/local_backend.h"
#include "experiments/sweep/slurm_backend.h"
#include "experiments/sweep/table_report.h"

namespace fs = std::filesystem;

namespace sg::cli {
namespace {

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<int64_t> ParseSeeds(const std::string& text) {
  std::vector<int64_t> seeds;
  for (const std::string& s : SplitList(text)) {
    if (s.find_first_not_of("0123456789") != std::string::npos || s.size() > 9)
      throw Error("--seeds",
                  "expects non-negative integers separated by commas, got '" + text + "'");
    seeds.push_back(std::stoll(s));
  }
  if (seeds.empty()) throw Error("--seeds", "expects at least one seed");
  return seeds;
}

void PrintPlan(const sweep::TablePlan& plan) {
  for (const sweep::TableStep& step : plan.steps) {
    std::cout << step.id << " (" << step.label << ")";
    if (step.parent >= 0) std::cout << " after " << plan.steps[step.parent].id;
    std::cout << (sweep::StepDone(step) ? " [done]" : "") << "\n";
    for (const auto& args : step.commands) {
      std::cout << "  supergseg";
      for (const std::string& a : args)
        std::cout << " " << (a.find_first_of(" [],") == std::string::npos ? a : "'" + a + "'");
      std::cout << "\n";
    }
  }
}

}  // namespace

int RunTable(const Invocation& invocation) {
  if (invocation.positional.size() != 1)
    throw Error(
        "table",
        "expects one table file, e.g. supergseg table experiments/tables/stage3_methods.yaml");
  if (FLAGS_backend != "local" && FLAGS_backend != "slurm")
    throw Error("--backend", "expects local or slurm, got '" + FLAGS_backend + "'");
  const sweep::TableSpec spec =
      sweep::ReadTableSpec(invocation.positional[0], SG_DEFAULT_CONFIG_DIR);
  sweep::TableOptions options;
  options.out = FLAGS_out.empty() ? fs::path("runs") / "tables" / spec.name : fs::path(FLAGS_out);
  options.out = fs::absolute(options.out).lexically_normal();
  for (const std::string& s : SplitList(FLAGS_scenes))
    options.scenes.push_back(fs::absolute(s).lexically_normal());
  if (!FLAGS_seeds.empty()) options.seeds = ParseSeeds(FLAGS_seeds);
  options.overrides = invocation.overrides;
  if (FLAGS_resume && FLAGS_overwrite)
    throw Error("--resume", "and --overwrite exclude each other");
  const sweep::TablePlan plan = sweep::MakeTablePlan(spec, options);
  // /proc/self/exe: local children run this very binary, even if a rebuild replaces the file
  // meanwhile; cluster jobs need its path.
  const fs::path self = "/proc/self/exe";

  // What a cluster task runs: one step, or the merge.
  if (!FLAGS_step.empty()) {
    for (size_t i = 0; i < plan.steps.size(); ++i)
      if (plan.steps[i].id == FLAGS_step) {
        std::cout << "table " << spec.name << ": step " << FLAGS_step << " (" << plan.steps[i].label
                  << ")"
                  << (sweep::RunStepOnce(plan, static_cast<int>(i), self) ? " done"
                                                                          : " was already done")
                  << "\n";
        return 0;
      }
    throw Error("--step", "'" + FLAGS_step + "' is not a step of this table's plan");
  }
  if (FLAGS_merge) {
    const sweep::TableResults results = sweep::WriteTableResults(plan);
    std::cout << results.markdown.substr(0, results.markdown.find("\n## Variants")) << "\nwrote "
              << (options.out / "table.md").string() << "\n";
    return 0;
  }

  std::cout << "table " << spec.name << ": " << spec.variants.size() << " variants x "
            << plan.scene_names.size() << " scene(s) x " << plan.options.seeds.size()
            << " seed(s) = " << plan.runs.size() << " runs in " << plan.steps.size() << " steps ("
            << plan.runs.size() * sweep::kTableStages - plan.steps.size()
            << " stage runs saved by sharing)\n";
  // The arguments that rebuild this plan, for the cluster tasks.
  std::vector<std::string> table_args{fs::absolute(spec.file).string(), "--out",
                                      options.out.string()};
  std::string seeds;
  for (int64_t seed : plan.options.seeds)
    seeds += (seeds.empty() ? "" : ",") + std::to_string(seed);
  table_args.insert(table_args.end(), {"--seeds", seeds});
  if (!options.scenes.empty()) {
    std::string scenes;
    for (const fs::path& p : options.scenes) scenes += (scenes.empty() ? "" : ",") + p.string();
    table_args.insert(table_args.end(), {"--scenes", scenes});
  }
  for (const std::string& kv : options.overrides)
    table_args.insert(table_args.end(), {"--set", kv});
  sweep::SlurmOptions slurm{FLAGS_partition, FLAGS_time, FLAGS_mem, FLAGS_cpus, FLAGS_dry_run};
  if (FLAGS_backend == "local" &&
      (!FLAGS_partition.empty() || !FLAGS_time.empty() || FLAGS_cpus || !FLAGS_mem.empty()))
    throw Error("--partition",
                "--partition, --time, --cpus and --mem are options of --backend slurm");
  if (FLAGS_dry_run) {
    if (FLAGS_backend == "slurm") {
      const sweep::SlurmSubmission s =
          sweep::SubmitTableToSlurm(plan, table_args, fs::read_symlink(self), slurm);
      std::cout << s.scripts << "\n# submitted with:\n" << s.commands;
    } else
      PrintPlan(plan);
    return 0;
  }
  const fs::path plan_file = options.out / "plan.json";
  if (fs::exists(plan_file) && !FLAGS_resume && !FLAGS_overwrite)
    throw Error(options.out,
                "holds a table run; pass --resume to continue it or --overwrite to start again");
  if (!fs::exists(plan_file) && fs::exists(options.out) && !fs::is_empty(options.out) &&
      !FLAGS_overwrite)
    throw Error(options.out, "exists and is not a table run; pass --overwrite to replace it");
  if (FLAGS_overwrite) fs::remove_all(options.out);
  fs::create_directories(options.out);
  nlohmann::json j{{"table", fs::absolute(spec.file).string()},
                   {"arguments", table_args},
                   {"steps", nlohmann::json::array()}};
  for (const sweep::TableStep& step : plan.steps)
    j["steps"].push_back({{"id", step.id},
                          {"dir", step.dir.string()},
                          {"commands", step.commands},
                          {"parent", step.parent >= 0 ? plan.steps[step.parent].id : ""}});
  WriteFileAtomic(plan_file, j.dump(2) + "\n");
  WriteFileAtomic(options.out / "table.yaml", ReadFileBytes(spec.file));

  if (FLAGS_backend == "slurm") {
    const sweep::SlurmSubmission sub =
        sweep::SubmitTableToSlurm(plan, table_args, fs::read_symlink(self), slurm);
    for (const auto& [stage, job] : sub.arrays)
      std::cout << "  submitted " << stage << ": job " << job << "\n";
    std::cout << "  merge job " << sub.merge_job << " writes "
              << (options.out / "table.md").string() << " when they finish; scripts and logs in "
              << (options.out / "slurm").string()
              << "/; after failed or preempted tasks, run the same command with --resume\n";
    return 0;
  }
  sweep::RunTableLocally(plan, self);
  const sweep::TableResults results = sweep::WriteTableResults(plan);
  std::cout << "\n" << results.markdown.substr(0, results.markdown.find("\n## Variants")) << "\n";
  std::cout << "wrote " << (options.out / "table.md").string()
            << " (and table.csv, runs.csv, plots)\n";
  return 0;
}

}  // namespace sg::cli
