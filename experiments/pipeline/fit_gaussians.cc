#include "experiments/pipeline/fit_gaussians.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/ply.h"
#include "core/model/gaussian_model.h"
#include "core/optim/adam.h"
#include "core/optim/stochastic_driver.h"
#include "core/progress.h"
#include "core/visualize.h"
#include "losses/costs/photometric_cost.h"
#include "losses/kernels/image_losses.h"
#include "rasterizer/spherical_harmonics.h"

namespace fs = std::filesystem;

namespace sg {
double ImagePsnr(const cv::Mat& rendered, const cv::Mat& target) {
  const std::vector<float> a = PlanarFromImage(rendered), b = PlanarFromImage(target);
  return Psnr(PlanarImage{a.data(), 3, rendered.rows, rendered.cols},
              PlanarImage{b.data(), 3, target.rows, target.cols});
}

cv::Mat RenderGaussianModel(const ParameterStore& store, int max_sh_degree, int active_sh_degree,
                            const Camera& camera, const Pose& pose, const float background[3]) {
  const int n = GaussianModel::Count(store), K = raster::ShCoefficients(max_sh_degree);
  auto floats = [&](const char* name) {
    const TensorView t = store.Get(name);
    return std::vector<float>(t.data, t.data + t.size());
  };
  const std::vector<float> means = floats(GaussianModel::kMeans),
                           scales = floats(GaussianModel::kLogScales),
                           rotations = floats(GaussianModel::kRotations),
                           logits = floats(GaussianModel::kOpacity),
                           dc = floats(GaussianModel::kShDc);
  const std::vector<float> rest =
      max_sh_degree > 0 ? floats(GaussianModel::kShRest) : std::vector<float>();
  std::vector<float> sh(size_t(3) * K * n);
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) sh[size_t(i) * K * 3 + c] = dc[3 * i + c];
    for (int k = 0; k < 3 * (K - 1); ++k)
      sh[size_t(i) * K * 3 + 3 + k] = rest[size_t(i) * 3 * (K - 1) + k];
  }
  raster::ShInputs sh_in{n, active_sh_degree, max_sh_degree, sh.data(), means.data(), {}};
  const Eigen::Vector3d centre = pose.Center();
  for (int k = 0; k < 3; ++k) sh_in.camera_center[k] = static_cast<float>(centre[k]);
  std::vector<float> colors(size_t(3) * n);
  raster::EvaluateSh(sh_in, colors.data());
  raster::Rasterizer rasterizer;
  raster::RenderOutput out;
  rasterizer.Forward(
      ToRasterCamera(camera, pose),
      {n, 3, means.data(), scales.data(), rotations.data(), logits.data(), colors.data()},
      {background, false}, &out);
  return ImageFromPlanar(out.image.data(), camera.height, camera.width);
}

FitGaussiansResult FitGaussians(const Dataset& d, const Config& config, const fs::path& out_dir) {
  const auto start = std::chrono::steady_clock::now();
  const int iterations = static_cast<int>(config.GetInt("gaussians.iterations"));
  const int max_degree = static_cast<int>(config.GetInt("gaussians.sh_degree"));
  const uint64_t seed = static_cast<uint64_t>(config.GetInt("gaussians.seed"));
  const std::vector<double> bg = config.GetDoubleList("scene.background");
  const float background[3] = {float(bg[0]), float(bg[1]), float(bg[2])};
  for (int v : d.train)
    if (d.views[v].rgb.empty()) throw Error(d.views[v].image_path, "image not loaded");

  // Initial cloud: the seed points, or random points in 3DGS's cube for NeRF-synthetic scenes.
  std::mt19937_64 rng(seed);
  std::vector<Eigen::Vector3f> points = d.seed_points, colors = d.seed_colors;
  if (points.empty()) {
    std::uniform_real_distribution<float> u(0, 1);
    const int n = static_cast<int>(config.GetInt("gaussians.random_init_points"));
    for (int i = 0; i < n; ++i) {
      points.emplace_back(2.6f * u(rng) - 1.3f, 2.6f * u(rng) - 1.3f, 2.6f * u(rng) - 1.3f);
      colors.emplace_back(u(rng), u(rng), u(rng));
    }
  }
  ParameterStore store;
  GaussianModel::Initialize(&store, points, colors, max_degree);
  const double extent = CameraExtent(d);

  // Learning rates (3DGS training_setup), Adam eps 1e-15 as 3DGS sets.
  AdamSettings defaults;
  defaults.eps = 1e-15;
  Adam adam(store, defaults);
  auto constant = [&](double lr) {
    AdamSettings s = defaults;
    s.lr = ExponentialSchedule::Constant(lr);
    return s;
  };
  AdamSettings position = defaults;
  position.lr = {config.GetDouble("gaussians.lr_position") * extent,
                 config.GetDouble("gaussians.lr_position_final") * extent, 0, 1.0, iterations};
  adam.Configure(GaussianModel::kMeans, position);
  adam.Configure(GaussianModel::kShDc, constant(config.GetDouble("gaussians.lr_feature")));
  adam.Configure(GaussianModel::kShRest, constant(config.GetDouble("gaussians.lr_feature") / 20));
  adam.Configure(GaussianModel::kOpacity, constant(config.GetDouble("gaussians.lr_opacity")));
  adam.Configure(GaussianModel::kLogScales, constant(config.GetDouble("gaussians.lr_scaling")));
  adam.Configure(GaussianModel::kRotations, constant(config.GetDouble("gaussians.lr_rotation")));

  // One photometric cost per training view, rebuilt whenever densification changes the count.
  std::vector<std::vector<float>> targets;
  for (int v : d.train) targets.push_back(PlanarFromImage(d.views[v].rgb));
  PhotometricCost::Options cost_options;
  cost_options.loss.lambda_ssim = config.GetDouble("gaussians.lambda_ssim");
  cost_options.background = {background[0], background[1], background[2]};
  std::vector<PhotometricCost*> costs(d.train.size(), nullptr);
  int active_degree = 0;
  const std::vector<std::string> tensors = GaussianModel::TensorNames(max_degree);
  StochasticDriver driver(store, adam, [&](ceres::Problem&, StochasticDriver& drv) {
    const int n = GaussianModel::Count(store);
    for (size_t k = 0; k < d.train.size(); ++k) {
      const View& view = d.views[d.train[k]];
      costs[k] = new PhotometricCost(n, max_degree, ToRasterCamera(view.camera, view.pose),
                                     targets[k], cost_options);
      costs[k]->set_active_sh_degree(active_degree);
      drv.AddResidualBlock(static_cast<int>(k), costs[k], nullptr, tensors);
    }
  });

  // Densification statistics (3DGS xyz_gradient_accum / denom), kept as companions of the
  // opacity tensor so they follow pruning and cloning.
  const int opacity_index = store.Index(GaussianModel::kOpacity);
  DensifyOptions densify;
  densify.grad_threshold = config.GetDouble("gaussians.densify_grad_threshold");
  densify.percent_dense = config.GetDouble("gaussians.percent_dense");
  densify.min_opacity = config.GetDouble("gaussians.prune_opacity");
  densify.scene_extent = extent;
  const int densify_from = static_cast<int>(config.GetInt("gaussians.densify_from"));
  const int densify_until = static_cast<int>(config.GetInt("gaussians.densify_until"));
  const int densify_every = static_cast<int>(config.GetInt("gaussians.densify_every"));
  const int reset_every = static_cast<int>(config.GetInt("gaussians.opacity_reset_every"));
  const int sh_every = static_cast<int>(config.GetInt("gaussians.sh_increase_every"));
  const int max_gaussians = static_cast<int>(config.GetInt("gaussians.max_gaussians"));

  uint64_t built_layout = store.layout_version();
  ViewSampler sampler(seed);
  std::vector<int> views(d.train.size());
  for (size_t k = 0; k < views.size(); ++k) views[k] = static_cast<int>(k);
  Progress progress("fit-gaussians");
  double ema = 0, psnr_ema = 0;
  for (int it = 1; it <= iterations; ++it) {
    if (it % sh_every == 0 && active_degree < max_degree) {
      ++active_degree;
      for (PhotometricCost* c : costs) c->set_active_sh_degree(active_degree);
    }
    const int k = sampler.Next(views);
    const double loss = driver.Step(k);
    ema = it == 1 ? loss : 0.4 * loss + 0.6 * ema;
    psnr_ema = it == 1 ? costs[k]->last_psnr() : 0.4 * costs[k]->last_psnr() + 0.6 * psnr_ema;
    if (it < densify_until) {
      double* accum = store.Companion(opacity_index, "densify.grad", 1);
      double* denom = store.Companion(opacity_index, "densify.count", 1);
      const std::vector<float>& g = costs[k]->last_mean2d_gradient();
      const std::vector<uint8_t>& seen = costs[k]->last_visible();
      for (size_t i = 0; i < g.size(); ++i)
        if (seen[i]) accum[i] += g[i], denom[i] += 1;
      if (it > densify_from && it % densify_every == 0) {
        const int n = GaussianModel::Count(store);
        std::vector<double> mean_grad(n);
        for (int i = 0; i < n; ++i) mean_grad[i] = denom[i] > 0 ? accum[i] / denom[i] : 0.0;
        if (n >= max_gaussians) std::fill(mean_grad.begin(), mean_grad.end(), 0.0);  // prune only
        densify.prune_large = it > reset_every;
        DensifyAndPrune(&store, mean_grad, densify, rng);
        const int m = GaussianModel::Count(store);
        std::fill(store.Companion(opacity_index, "densify.grad", 1),
                  store.Companion(opacity_index, "densify.grad", 1) + m, 0.0);
        std::fill(store.Companion(opacity_index, "densify.count", 1),
                  store.Companion(opacity_index, "densify.count", 1) + m, 0.0);
      }
      if (it % reset_every == 0) ResetOpacity(&store, {Adam::kFirstMoment, Adam::kSecondMoment});
      if (store.layout_version() != built_layout) {
        driver.Rebuild();
        built_layout = store.layout_version();
      }
    }
    if (it % 10 == 0 || it == iterations) {
      std::ostringstream detail;
      detail << std::fixed << std::setprecision(4) << "loss " << ema << std::setprecision(2)
             << " PSNR " << psnr_ema << " Gaussians " << GaussianModel::Count(store);
      progress.Update(it, iterations, detail.str());
    }
  }

  FitGaussiansResult result;
  result.iterations = iterations;
  result.gaussians = GaussianModel::Count(store);
  result.train_loss = ema;
  WriteGaussianPly(out_dir / "point_cloud.ply", GaussianModel::ToCloud(store, max_degree));
  nlohmann::json per_view = nlohmann::json::object();
  for (int v : d.test) {
    const View& view = d.views[v];
    const cv::Mat render =
        RenderGaussianModel(store, max_degree, active_degree, view.camera, view.pose, background);
    const double psnr = ImagePsnr(render, view.rgb);
    result.test_views.push_back(view.name);
    result.test_psnr.push_back(psnr);
    per_view[view.name] = psnr;
    std::string file = view.name;
    std::replace(file.begin(), file.end(), '/', '_');
    WritePng(out_dir / "renders" / (file + ".png"), TileImages({render, view.rgb}, 2));
  }
  for (double p : result.test_psnr) result.mean_test_psnr += p / result.test_psnr.size();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  nlohmann::json metrics{{"iterations", iterations},    {"gaussians", result.gaussians},
                         {"seconds", result.seconds},   {"train_loss_ema", result.train_loss},
                         {"test_views", d.test.size()}, {"mean_test_psnr", result.mean_test_psnr},
                         {"test_psnr", per_view}};
  WriteFileAtomic(out_dir / "metrics.json", metrics.dump(2) + "\n");
  return result;
}

}  // namespace sg
