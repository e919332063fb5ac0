// One subcommand of `supergseg`: its name, one-line summary, the flags it takes and its body.
#pragma once

#include <string>
#include <vector>

namespace sg::cli {

struct Invocation {
  std::vector<std::string> overrides;   // values of --set key=value, in order
  std::vector<std::string> positional;  // arguments that are not flags
};

struct Command {
  std::string name;
  std::string summary;
  std::string usage;               // e.g. "--out DIR [--seed N] [--preset NAME]"
  std::vector<std::string> flags;  // gflags names it accepts; "set" means --set
  int (*run)(const Invocation&) = nullptr;
};

// The commands, in the order `supergseg --help` lists them.
const std::vector<Command>& Commands();

int RunSynth(const Invocation&);
int RunInspect(const Invocation&);
int RunDemo(const Invocation&);
int RunPlugins(const Invocation&);
int RunConfig(const Invocation&);
int RunFitGaussians(const Invocation&);
int RunRender(const Invocation&);
int RunTrain(const Invocation&);
int RunClick(const Invocation&);
int RunQuery(const Invocation&);
int RunEval(const Invocation&);
int RunTable(const Invocation&);
int RunReport(const Invocation&);
int RunView(const Invocation&);

}  // namespace sg::cli
