#include "experiments/cli/commands.h"

#include <iostream>

namespace sg::cli {

int Main(int, char**) {
  std::cerr << "supergseg: no subcommands yet\n";
  return 1;
}

}  // namespace sg::cli
