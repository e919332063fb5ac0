#include <iostream>

#include "core/dataset.h"
#include "core/error.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"

namespace sg::cli {

int RunInspect(const Invocation& invocation) {
  const Config config = LoadRunConfig(invocation);
  const std::string data = FLAGS_data.empty() ? config.GetString("scene.path") : FLAGS_data;
  if (data.empty()) throw Error("--data", "required (or set scene.path in the config)");
  const Dataset d = LoadDataset(data, DatasetOptions::FromConfig(config));
  std::cout << DescribeDataset(d);
  return 0;
}

}  // namespace sg::cli
