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
#include "core/model/random_init.h"
#include "core/optim/adam.h"
#include "core/optim/stochastic_driver.h"
#include "core/optim/training_loop.h"
#include "core/visualize.h"
#include "experiments/pipeline/run_folder.h"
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

namespace {

// The initial cloud: the seed points, or random points in 3DGS's cube with random colours.
void InitialCloud(const Dataset& d, const Config& config, std::mt19937_64& rng,
                  std::vector<Eigen::Vector3f>* points, std::vector<Eigen::Vector3f>* colors) {
  *points = d.seed_points;
  *colors = d.seed_colors;
  if (!points->empty()) return;
  std::uniform_real_distribution<float> u(0, 1);
  const float h = kRandomInitHalfExtent;
  const int n = static_cast<int>(config.GetInt("gaussians.random_init_points"));
  for (int i = 0; i < n; ++i) {
    points->emplace_back(2 * h * u(rng) - h, 2 * h * u(rng) - h, 2 * h * u(rng) - h);
    colors->emplace_back(u(rng), u(rng), u(rng));
  }
}

// Learning rates of 3DGS's training_setup, Adam eps 1e-15 as 3DGS sets.
void ConfigureAdam(Adam* adam, const Config& config, double extent, int iterations,
                   const AdamSettings& defaults) {
  auto constant = [&](double lr) {
    AdamSettings s = defaults;
    s.lr = ExponentialSchedule::Constant(lr);
    return s;
  };
  AdamSettings position = defaults;
  position.lr = {config.GetDouble("gaussians.lr_position") * extent,
                 config.GetDouble("gaussians.lr_position_final") * extent, 0, 1.0, iterations};
  adam->Configure(GaussianModel::kMeans, position);
  adam->Configure(GaussianModel::kShDc, constant(config.GetDouble("gaussians.lr_feature")));
  adam->Configure(GaussianModel::kShRest, constant(config.GetDouble("gaussians.lr_feature") / 20));
  adam->Configure(GaussianModel::kOpacity, constant(config.GetDouble("gaussians.lr_opacity")));
  adam->Configure(GaussianModel::kLogScales, constant(config.GetDouble("gaussians.lr_scaling")));
  adam->Configure(GaussianModel::kRotations, constant(config.GetDouble("gaussians.lr_rotation")));
}

// 3DGS's densification schedule (densify_from_iter, densify_until_iter,
// densification_interval, opacity_reset_interval) and the SH degree's rise.
struct DensifySchedule {
  int from, until, every, reset_every, sh_every, max_gaussians;
  static DensifySchedule FromConfig(const Config& c) {
    return {static_cast<int>(c.GetInt("gaussians.densify_from")),
            static_cast<int>(c.GetInt("gaussians.densify_until")),
            static_cast<int>(c.GetInt("gaussians.densify_every")),
            static_cast<int>(c.GetInt("gaussians.opacity_reset_every")),
            static_cast<int>(c.GetInt("gaussians.sh_increase_every")),
            static_cast<int>(c.GetInt("gaussians.max_gaussians"))};
  }
};

}  // namespace

FitGaussiansResult FitGaussians(const Dataset& d, const Config& config, const fs::path& out_dir) {
  const auto start = std::chrono::steady_clock::now();
  const int iterations = static_cast<int>(config.GetInt("gaussians.iterations"));
  const int max_degree = static_cast<int>(config.GetInt("gaussians.sh_degree"));
  const uint64_t seed = static_cast<uint64_t>(config.GetInt("gaussians.seed"));
  const float* background = d.background.data();
  if (d.train.empty()) throw Error(d.root, "no training views");
  for (int v : d.train)
    if (d.views[v].rgb.empty()) throw Error(d.views[v].image_path, "image not loaded");

  std::mt19937_64 rng(seed);
  std::vector<Eigen::Vector3f> points, colors;
  InitialCloud(d, config, rng, &points, &colors);
  ParameterStore store;
  GaussianModel::Initialize(&store, points, colors, max_degree);
  const double extent = CameraExtent(d);
  AdamSettings defaults;
  defaults.eps = 1e-15;
  Adam adam(store, defaults);
  ConfigureAdam(&adam, config, extent, iterations, defaults);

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
  DensifyOptions densify = DensifyOptions::FromConfig(config, extent);
  const DensifySchedule schedule = DensifySchedule::FromConfig(config);
  TrainingLoopOptions loop;
  loop.stage = "fit-gaussians";
  loop.iterations = iterations;
  TrainingHooks hooks;
  hooks.tracked = {{"PSNR", false, 2}};
  hooks.values = [&](int view) { return std::vector<double>{costs[view]->last_psnr()}; };
  hooks.before_step = [&](int64_t it) {
    if (it % schedule.sh_every != 0 || active_degree >= max_degree) return;
    ++active_degree;
    for (PhotometricCost* c : costs) c->set_active_sh_degree(active_degree);
  };
  hooks.after_step = [&](int64_t it, int view) {
    if (it >= schedule.until) return;
    double* accum = store.Companion(opacity_index, "densify.grad", 1);
    double* denom = store.Companion(opacity_index, "densify.count", 1);
    const std::vector<float>& g = costs[view]->last_mean2d_gradient();
    const std::vector<uint8_t>& seen = costs[view]->last_visible();
    for (size_t i = 0; i < g.size(); ++i)
      if (seen[i]) accum[i] += g[i], denom[i] += 1;
    if (it > schedule.from && it % schedule.every == 0) {
      const int n = GaussianModel::Count(store);
      std::vector<double> mean_grad(n);
      for (int i = 0; i < n; ++i) mean_grad[i] = denom[i] > 0 ? accum[i] / denom[i] : 0.0;
      if (n >= schedule.max_gaussians) std::fill(mean_grad.begin(), mean_grad.end(), 0.0);
      densify.prune_large = it > schedule.reset_every;
      DensifyAndPrune(&store, mean_grad, densify, rng);
      const int m = GaussianModel::Count(store);
      for (const char* key : {"densify.grad", "densify.count"}) {
        double* stats = store.Companion(opacity_index, key, 1);
        std::fill(stats, stats + m, 0.0);
      }
    }
    if (it % schedule.reset_every == 0)
      ResetOpacity(&store, {Adam::kFirstMoment, Adam::kSecondMoment});
  };
  hooks.detail = [&] { return "Gaussians " + std::to_string(GaussianModel::Count(store)); };
  const TrainingResult trained = Train(driver, seed, loop, hooks);

  FitGaussiansResult result;
  result.iterations = iterations;
  result.gaussians = GaussianModel::Count(store);
  result.train_loss = trained.ema_loss;
  StageFolder out(out_dir);
  WriteGaussianPly(out.path() / "point_cloud.ply", GaussianModel::ToCloud(store, max_degree));
  nlohmann::json per_view = nlohmann::json::object();
  std::vector<Document::Row> rows;
  for (int v : d.test) {
    const View& view = d.views[v];
    const cv::Mat render =
        RenderGaussianModel(store, max_degree, active_degree, view.camera, view.pose, background);
    const double psnr = ImagePsnr(render, view.rgb);
    result.test_views.push_back(view.name);
    result.test_psnr.push_back(psnr);
    per_view[view.name] = psnr;
    rows.push_back({view.name, Fixed(psnr, 2)});
    WritePng(out.path() / "renders" / (view.FileStem() + ".png"),
             TileImages({render, view.rgb}, 2));
  }
  for (double p : result.test_psnr) result.mean_test_psnr += p / result.test_psnr.size();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const nlohmann::json metrics{
      {"iterations", iterations},    {"gaussians", result.gaussians},
      {"seconds", result.seconds},   {"train_loss_ema", result.train_loss},
      {"test_views", d.test.size()}, {"mean_test_psnr", result.mean_test_psnr},
      {"test_psnr", per_view}};
  Document summary("fit-gaussians");
  summary.Text(std::to_string(iterations) + " iterations in " + Fixed(result.seconds, 1) + " s; " +
               std::to_string(result.gaussians) +
               " Gaussians (`point_cloud.ply`); mean test PSNR " + Fixed(result.mean_test_psnr, 2) +
               " dB. Renders beside the images in renders/.");
  summary.Table({"test view", "PSNR (dB)"}, rows);
  out.Commit(metrics, summary, "summary.md", config);
  return result;
}

}  // namespace sg
