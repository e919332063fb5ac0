// `supergseg click --run RUN --view V --pixel X,Y --level instance|part [--out DIR]
// [--export DIR]`.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include "core/dataset.h"
#include "core/error.h"
#include "core/io/file.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/pipeline/click.h"
#include "experiments/pipeline/query.h"
#include "experiments/pipeline/selection_export.h"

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
  std::optional<StagedDirectory> exported;  // --export DIR: the selection as PLYs and masks
  SelectionExport e;
  if (!FLAGS_export.empty()) {
    exported.emplace(FLAGS_export, true);
    e = ExportSelection(d, loaded, r.keep_anchor, QueryOptions::FromConfig(config).alpha_threshold,
                        exported->path());
  }
  staged.Commit();
  if (exported) exported->Commit();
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
  if (exported)
    std::cout << "  exported " << e.object_gaussians << " Gaussians of the selection and "
              << e.rest_gaussians << " of the rest, masks in " << e.views << " views, to "
              << FLAGS_export << "/\n";
  return 0;
}

}  // namespace sg::cli
