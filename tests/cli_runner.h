// Runs the built `supergseg` executable for the command-line tests.
#pragma once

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

}  // namespace sg::testing
