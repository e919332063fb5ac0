// Runs a table's steps on this machine, one after another, each `supergseg` command as a child
// process (so a step's peak memory is its own). A step is done when its folder holds step.json
// (written last, atomically: wall time, peak resident memory, the commands); a step that did not
// finish is started again from its parent's outputs. So an interrupted table resumes where it
// stopped, and a cluster backend can run the same steps as independent jobs.
#pragma once

#include <filesystem>

#include "experiments/sweep/table_plan.h"

namespace sg::sweep {

bool StepDone(const TableStep& step);

// Prepares the step's folder (links to its parent's outputs) and runs its commands with
// `executable`; output goes to the folder's log.txt. Throws naming the step and the log on failure.
void RunStep(const TablePlan& plan, int step, const std::filesystem::path& executable);

// RunStep under the step's lock, unless it is done (or gets done while waiting for the lock);
// returns whether it ran.
bool RunStepOnce(const TablePlan& plan, int step, const std::filesystem::path& executable);

// Every step not yet done, in plan order, with a progress line per step.
void RunTableLocally(const TablePlan& plan, const std::filesystem::path& executable);

}  // namespace sg::sweep
