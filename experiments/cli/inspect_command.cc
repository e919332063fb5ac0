#include <iostream>
#include <sstream>

#include "core/dataset.h"
#include "core/error.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"

namespace sg::cli {

Eigen::Vector3f ParseBackground(const std::string& text) {
  std::stringstream s(text);
  Eigen::Vector3f c;
  char comma = ',';
  for (int k = 0; k < 3; ++k) {
    if ((k > 0 && !(s >> comma)) || comma != ',' || !(s >> c[k]) || !(c[k] >= 0 && c[k] <= 1))
      throw Error("--background", "expected R,G,B with values in [0, 1], got '" + text + "'");
  }
  if (!s.eof() && s.peek() != EOF) throw Error("--background", "trailing text in '" + text + "'");
  return c;
}

int RunInspect(const Invocation&) {
  if (FLAGS_data.empty()) throw Error("--data", "required: the scene folder");
  DatasetOptions options;
  options.background = ParseBackground(FLAGS_background);
  options.labels_dir = FLAGS_labels;
  const Dataset d = LoadDataset(FLAGS_data, options);
  std::cout << DescribeDataset(d);
  return 0;
}

}  // namespace sg::cli
