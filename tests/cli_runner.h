// Runs the built `supergseg` executable for the command-line tests.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/io/file.h"
#include "tests/test_paths.h"

namespace sg::testing {

struct CliResult {
  int exit_code = -1;
  std::string out, err;
};

// `supergseg <args>`, with stdout and stderr captured through files in `scratch`.
inline CliResult RunCli(const std::string& args, const std::filesystem::path& scratch) {
  const std::filesystem::path out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  const std::string command =
      "'" + CliPath().string() + "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadFileBytes(out), ReadFileBytes(err)};
}

// A path quoted for the shell.
inline std::string Q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// Short stages 2 (k-means, 20 SuperGs) and 3 (20 steps) on a run whose stage 1 is done; a failure
// fails the calling test with the command's error output.
inline void TrainShortStagesTwoAndThree(const std::filesystem::path& run,
                                        const std::filesystem::path& scratch) {
  const CliResult two = RunCli("train --stage 2 --out " + Q(run) +
                                   " --set stage2.clustering=kmeans --set stage2.num_superg=20",
                               scratch);
  ASSERT_EQ(two.exit_code, 0) << two.err;
  const CliResult three =
      RunCli("train --stage 3 --out " + Q(run) + " --set stage3.iterations=20", scratch);
  ASSERT_EQ(three.exit_code, 0) << three.err;
}

}  // namespace sg::testing
