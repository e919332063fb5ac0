#include "experiments/sweep/slurm_backend.h"

#include <sys/wait.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"
#include "experiments/sweep/local_backend.h"

namespace fs = std::filesystem;

namespace sg::sweep {
namespace {

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string Header(const TablePlan& plan, const std::string& name, const SlurmOptions& o,
                   const fs::path& logs) {
  std::ostringstream s;
  s << "#!/bin/bash\n#SBATCH --job-name=sg-" << plan.spec.name << "-" << name << "\n";
  if (!o.partition.empty()) s << "#SBATCH --partition=" << o.partition << "\n";
  if (!o.time.empty()) s << "#SBATCH --time=" << o.time << "\n";
  if (o.cpus > 0) s << "#SBATCH --cpus-per-task=" << o.cpus << "\n";
  if (!o.mem.empty()) s << "#SBATCH --mem=" << o.mem << "\n";
  s << "#SBATCH --kill-on-invalid-dep=yes\n";
  if (name == "merge")
    s << "#SBATCH --output=" << (logs / "merge_%j.out").string() << "\n";
  else
    s << "#SBATCH --output=" << (logs / (name + "_%A_%a.out")).string() << "\n";
  s << "set -euo pipefail\n";
  return s.str();
}

std::string Command(const fs::path& executable, const std::vector<std::string>& args) {
  std::string c = "exec " + Quote(executable.string()) + " table";
  for (const std::string& a : args) c += " " + Quote(a);
  return c;
}

// The sbatch command line that submits `script` after `dependency` (e.g. "afterok:123"; none
// when empty), printing only the job id.
std::string SbatchCommand(const fs::path& script, const std::string& dependency) {
  std::string command = "sbatch --parsable";
  if (!dependency.empty()) command += " --dependency=" + dependency;
  return command + " " + Quote(script.string());
}

// Runs an sbatch command line and returns the job id.
std::string Sbatch(const fs::path& script, const std::string& dependency) {
  const std::string command = SbatchCommand(script, dependency) + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) throw Error("sbatch", "could not be started");
  std::string out;
  char buf[256];
  while (fgets(buf, sizeof(buf), pipe)) out += buf;
  const int status = pclose(pipe);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  if (status != 0 || out.empty() || out.find_first_not_of("0123456789;") != std::string::npos)
    throw Error("sbatch",
                "failed for " + script.string() + ": " + (out.empty() ? "no output" : out));
  return out.substr(0, out.find(';'));  // "id;cluster" on multi-cluster setups
}

// Submits (or, in a dry run, only records) one script after `dependency`. The record is a shell
// line: a dry run names each job id by a variable of its stage, so the printed lines form the
// chain a submission runs.
std::string Submit(const fs::path& script, const std::string& name, const std::string& dependency,
                   const SlurmOptions& options, std::string* commands) {
  *commands += name + "=$(" + SbatchCommand(script, dependency) + ")\n";
  return options.dry_run ? "$" + name : Sbatch(script, dependency);
}

}  // namespace

SlurmSubmission SubmitTableToSlurm(const TablePlan& plan,
                                   const std::vector<std::string>& table_args,
                                   const fs::path& executable, const SlurmOptions& options) {
  const fs::path dir = plan.options.out / "slurm", logs = dir / "logs";
  if (!options.dry_run) fs::create_directories(logs);
  SlurmSubmission submission;
  std::string previous;  // job id of the last array submitted
  nlohmann::json record{{"arrays", nlohmann::json::array()}};
  for (int s = 0; s < kTableStages; ++s) {
    std::string ids;
    int count = 0;
    for (const TableStep& step : plan.steps)
      if (static_cast<int>(step.stage) == s && !StepDone(step)) {
        ids += step.id + "\n";
        ++count;
      }
    if (count == 0) continue;
    const std::string name = TableStageName(static_cast<TableStage>(s));
    const fs::path steps_file = dir / (name + ".steps"), script = dir / (name + ".sbatch");
    std::vector<std::string> args = table_args;
    args.insert(args.end(), {"--step", "$id"});
    std::string body = Header(plan, name, options, logs);
    body.insert(body.find("#SBATCH --kill"),
                "#SBATCH --array=0-" + std::to_string(count - 1) + "\n");
    body += "id=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" " + Quote(steps_file.string()) + ")\n";
    std::string command = Command(executable, args);
    command.replace(command.find("'$id'"), 5, "\"$id\"");
    body += command + "\n";
    submission.scripts += "# " + script.string() + " (" + std::to_string(count) +
                          " tasks: " + steps_file.string() + ")\n" + body + "\n";
    if (!options.dry_run) {
      WriteFileAtomic(steps_file, ids);
      WriteFileAtomic(script, body);
    }
    previous = Submit(script, name, previous.empty() ? "" : "afterok:" + previous, options,
                      &submission.commands);
    if (options.dry_run) continue;
    submission.arrays.emplace_back(name, previous);
    record["arrays"].push_back({{"stage", name}, {"job", previous}, {"tasks", count}});
  }
  std::vector<std::string> args = table_args;
  args.push_back("--merge");
  const fs::path merge = dir / "merge.sbatch";
  const std::string body = Header(plan, "merge", options, logs) + Command(executable, args) + "\n";
  submission.scripts += "# " + merge.string() + "\n" + body;
  if (!options.dry_run) WriteFileAtomic(merge, body);
  submission.merge_job = Submit(merge, "merge", previous.empty() ? "" : "afterany:" + previous,
                                options, &submission.commands);
  if (!options.dry_run) {
    record["merge"] = submission.merge_job;
    WriteFileAtomic(dir / "submission.json", record.dump(2) + "\n");
  }
  return submission;
}

}  // namespace sg::sweep
