#pragma once

namespace sg::cli {

// Dispatches `supergseg <subcommand> [flags]`; returns the process exit code.
int Main(int argc, char** argv);

}  // namespace sg::cli
