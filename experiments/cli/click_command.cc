// `supergseg click --run RUN --view V --pixel X,Y --level instance|part [--out DIR]`.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "core/dataset.h"
#include "core/error.h"
#include "core/io/file.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/pipeline/click.h"

namespace fs = std::filesystem;

namespace sg::cli {

int RunClick(const Invocation& invocation) {
  if (FLAGS_run.empty()) throw Error("--run", "required: a run folder with stages 1 and 2");
  const fs::path run = FLAGS_run;
  int x = 0, y = 0;
  {
    std::istringstream in(FLAGS_pixel);
    char comma = 0;
    if (!(in >> x >> comma >> y) || comma != ',' || !in.eof())
      throw Error("--pixel", "expects X,Y (integers), got '" + FLAGS_pixel + "'");
  }
  const RunScene scene = LoadRunScene(run, invocation);
  const Config& config = scene.config;
  const Dataset& d = scene.dataset;
  SuperGRun loaded;
  LoadSuperGRun(run, &loaded);
  RegroupFromFlags(config, &loaded.superg);
  const fs::path out = FLAGS_out.empty()
                           ? run / "clicks" /
                                 ("view" + std::to_string(FLAGS_view) + "_" + std::to_string(x) +
                                  "_" + std::to_string(y) + "_" + FLAGS_level)
                           : fs::path(FLAGS_out);
  StagedDirectory staged(out, true);
  const ClickResult r = Click(d, loaded, config, FLAGS_view, x, y, FLAGS_level, staged.path());
  staged.Commit();
  std::cout << "click at (" << x << ", " << y << ") of " << r.view << ": SuperG " << r.superg
            << ", instance " << r.instance << ", part " << r.part;
  if (FLAGS_level == "instance") {
    std::cout << "; the instance's parts:";
    for (int p : r.parts) std::cout << " " << p;
  } else {
    std::cout << "; its parent instance " << r.instance;
  }
  if (r.mean_iou >= 0)
    std::cout << std::fixed << std::setprecision(3) << "\n  mean IoU with the true " << FLAGS_level
              << " over " << r.views.size() << " test views: " << r.mean_iou;
  std::cout << "\n  wrote " << out.string() << "/ (a PNG per test view, click.json)\n";
  return 0;
}

}  // namespace sg::cli
