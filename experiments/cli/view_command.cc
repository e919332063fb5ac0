// `supergseg view --run RUN --out DIR`: a self-contained static page of the run (index.html, the
// bundled renderer and data/), for a browser from disk or any static server.
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "core/error.h"
#include "core/io/file.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/pipeline/viewer_data.h"

namespace fs = std::filesystem;

namespace sg::cli {
namespace {

// The page's assets, built by the CMake target `viewer` (npm and esbuild): SG_VIEWER_ASSETS, else
// the build's folder.
fs::path ViewerAssets() {
  const char* env = std::getenv("SG_VIEWER_ASSETS");
  const fs::path dir = env && *env ? fs::path(env) : fs::path(SG_VIEWER_ASSETS_DIR);
  for (const char* file : {"index.html", "viewer.bundle.js"})
    if (!fs::exists(dir / file))
      throw Error(dir / file,
                  "missing: the viewer was not built (`cmake --build BUILD --target viewer` needs "
                  "npm and the npm registry; see experiments/viewer/README.md)");
  return dir;
}

}  // namespace

int RunView(const Invocation& invocation) {
  if (FLAGS_run.empty())
    throw Error("--run",
                "required: a run folder with stages 1 and 2 (3 for "
                "text queries)");
  const fs::path run = FLAGS_run;
  const fs::path assets = ViewerAssets();
  const RunScene rs = LoadRunScene(run, invocation);
  const fs::path out = FLAGS_out.empty() ? run / "viewer" : fs::path(FLAGS_out);
  StagedDirectory staged(out, true);
  const ViewerData v = WriteViewerData(rs.dataset, rs.config, run, staged.path());
  size_t bytes = v.bytes;
  for (const auto& entry : fs::directory_iterator(assets))
    if (entry.is_regular_file()) {
      fs::copy_file(entry.path(), staged.path() / entry.path().filename());
      bytes += fs::file_size(entry.path());
    }
  bytes += fs::file_size(staged.path() / "scene.ply");
  staged.Commit();
  std::cout << "view: " << v.gaussians << " Gaussians, " << v.superg << " SuperGs, " << v.instances
            << " instances, " << v.parts << " parts, " << v.views << " test-view cameras";
  if (v.queries)
    std::cout << ", " << v.vocabulary << " query texts\n";
  else
    std::cout << "\n  queries disabled: " << v.queries_disabled << "\n";
  std::cout << std::fixed << std::setprecision(1) << "  wrote " << out.string() << "/ ("
            << bytes / 1e6 << " MB): open " << (out / "index.html").string()
            << " in a browser (from disk or served)\n";
  return 0;
}

}  // namespace sg::cli
