// `supergseg fit-gaussians` (vanilla 3DGS) and `supergseg render` (a 3DGS PLY from a scene's
// views).
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/dataset.h"
#include "core/error.h"
#include "core/io/file.h"
#include "core/io/folder_lock.h"
#include "core/io/image.h"
#include "core/io/ply.h"
#include "core/model/gaussian_model.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/pipeline/fit_gaussians.h"

namespace fs = std::filesystem;

namespace sg::cli {
namespace {

std::string DataPath(const Config& config) {
  const std::string data = FLAGS_data.empty() ? config.GetString("scene.path") : FLAGS_data;
  if (data.empty()) throw Error("--data", "required (or set scene.path in the config)");
  return data;
}

}  // namespace

int RunFitGaussians(const Invocation& invocation) {
  Config config = LoadRunConfig(invocation);
  if (FLAGS_out.empty()) throw Error("--out", "required: the run folder to write");
  const fs::path run = FLAGS_out;
  const FolderLock hold(run, CommandLine());
  std::error_code ec;
  if (fs::exists(run, ec) && !fs::is_empty(run, ec) && !FLAGS_overwrite)
    throw Error(run, "already exists and is not empty (choose another --out or pass --overwrite)");
  const Dataset d = LoadDataset(DataPath(config), DatasetOptions::FromConfig(config));
  std::cout << "fit-gaussians: " << d.train.size() << " training views, " << d.test.size()
            << " test views, " << config.GetInt("gaussians.iterations") << " iterations\n";
  const FitGaussiansResult r = FitGaussians(d, config, run);
  std::cout << std::fixed << std::setprecision(2) << "  " << r.gaussians << " Gaussians after "
            << r.iterations << " iterations in " << r.seconds << " s; mean test PSNR "
            << r.mean_test_psnr << " dB over " << r.test_psnr.size() << " views\n  wrote "
            << (run / "point_cloud.ply").string() << ", renders/, metrics.json, summary.md\n";
  return 0;
}

int RunRender(const Invocation& invocation) {
  const Config config = LoadRunConfig(invocation);
  if (FLAGS_ply.empty()) throw Error("--ply", "required: a 3DGS PLY to render");
  if (FLAGS_out.empty()) throw Error("--out", "required: the folder for the PNGs");
  const GaussianCloud cloud = ReadGaussianPly(FLAGS_ply);
  ParameterStore store;
  GaussianModel::FromCloud(&store, cloud);
  const Dataset d = LoadDataset(DataPath(config), DatasetOptions::FromConfig(config));
  StagedDirectory out(FLAGS_out, FLAGS_overwrite);
  const std::vector<int>& views = d.EvaluationViews();
  nlohmann::json psnr = nlohmann::json::object();
  double mean = 0;
  for (int v : views) {
    const View& view = d.views[v];
    const cv::Mat image = RenderGaussianModel(store, cloud.sh_degree, cloud.sh_degree, view.camera,
                                              view.pose, d.background.data());
    WritePng(out.path() / (view.FileStem() + ".png"), image);
    const double p = ImagePsnr(image, view.rgb);
    psnr[view.name] = p;
    mean += p / views.size();
  }
  WriteFileAtomic(out.path() / "psnr.json",
                  nlohmann::json{{"mean", mean}, {"views", psnr}}.dump(2) + "\n");
  out.Commit();
  std::cout << std::fixed << std::setprecision(2) << "rendered " << views.size() << " views of "
            << cloud.size() << " Gaussians: mean PSNR " << mean << " dB -> " << FLAGS_out << "\n";
  return 0;
}

}  // namespace sg::cli
