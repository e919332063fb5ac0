#include <iostream>

#include "experiments/cli/command.h"
#include "experiments/cli/run_config.h"

namespace sg::cli {

int RunConfig(const Invocation& invocation) {
  std::cout << LoadRunConfig(invocation).ToYaml();
  return 0;
}

}  // namespace sg::cli
