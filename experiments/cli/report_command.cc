// `supergseg report --run RUN`: RUN/report.md and a self-contained RUN/report.html from what the
// run's stages and evaluations wrote.
#include <filesystem>
#include <iostream>

#include "core/error.h"
#include "core/io/folder_lock.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/pipeline/run_report.h"

namespace sg::cli {

int RunReport(const Invocation&) {
  if (FLAGS_run.empty()) throw Error("--run", "required: the run folder to report on");
  const FolderLock hold(FLAGS_run, CommandLine());
  const int images = WriteRunReport(FLAGS_run);
  std::cout << "report: " << images << " images; wrote "
            << (std::filesystem::path(FLAGS_run) / "report.md").string() << " and report.html\n";
  return 0;
}

}  // namespace sg::cli
