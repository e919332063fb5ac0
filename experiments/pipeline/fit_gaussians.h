// Vanilla 3D Gaussian Splatting (`supergseg fit-gaussians`): 3DGS's training of a Gaussian cloud
// from posed RGB images, on the project's rasterizer, photometric Ceres cost and Adam driver.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "core/optim/parameter_store.h"
#include "core/raster_camera.h"
#include "rasterizer/rasterizer.h"

namespace sg {

struct FitGaussiansResult {
  int iterations = 0;
  int gaussians = 0;
  double seconds = 0;
  double train_loss = 0;  // smoothed, at the end
  std::vector<std::string> test_views;
  std::vector<double> test_psnr;  // per test view
  double mean_test_psnr = 0;
};

// PSNR (3DGS) between two CV_32FC3 images of one size.
double ImagePsnr(const cv::Mat& rendered, const cv::Mat& target);

// Renders the Gaussian model of `store` (GaussianModel layout) from a view: CV_32FC3 RGB.
cv::Mat RenderGaussianModel(const ParameterStore& store, int max_sh_degree, int active_sh_degree,
                            const Camera& camera, const Pose& pose, const float background[3]);

// Trains on the dataset's training views with the config's `gaussians.*` keys, then renders the
// test views. Writes the run folder `out_dir` (replacing it; it appears complete or not at all):
// point_cloud.ply (standard 3DGS PLY), renders/<view>.png (render beside ground truth),
// metrics.json, summary.md and config.yaml. Progress goes to stderr.
FitGaussiansResult FitGaussians(const Dataset& dataset, const Config& config,
                                const std::filesystem::path& out_dir);

}  // namespace sg
