// Runs a table on a Slurm cluster: one sbatch job array per stage (stage 1, 2, 3, evaluations),
// one array task per distinct step of that stage (so a step shared by several variants runs
// once), each array waiting for the previous one (afterok), and a final job that merges the
// results into the same table.md / table.csv as the local backend (afterany, so a partial table
// is still written, its missing runs listed). A task runs `supergseg table ... --step ID`: the
// step's work and its step.json are the local backend's, so a task that dies leaves nothing half
// written, and `--resume` submits only the steps that have no step.json.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "experiments/sweep/table_plan.h"

namespace sg::sweep {

struct SlurmOptions {
  std::string partition, time, mem;  // empty: the cluster's defaults
  int cpus = 0;                      // --cpus-per-task; 0: the default
  bool dry_run = false;              // print the scripts and sbatch lines, submit nothing
};

struct SlurmSubmission {
  std::vector<std::pair<std::string, std::string>>
      arrays;  // (stage, job id) of the submitted arrays
  std::string merge_job;
  std::string scripts;  // every script, as written (or as it would be)
  // The sbatch command lines in submission order, one shell line each (`stage1=$(sbatch ...)`,
  // then `--dependency=afterok:$stage1` ...): the ids a dry run cannot know are those variables.
  std::string commands;
};

// `table_args`: the `supergseg table` arguments that rebuild this plan (file, --out, --seeds,
// --scenes, --set ...); each task appends --step ID and the merge job --merge.
SlurmSubmission SubmitTableToSlurm(const TablePlan& plan,
                                   const std::vector<std::string>& table_args,
                                   const std::filesystem::path& executable,
                                   const SlurmOptions& options);

}  // namespace sg::sweep
