#include "experiments/pipeline/fit_gaussians.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/ply.h"
#include "core/model/gaussian_model.h"
#include "core/synthetic/scene_writer.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

// A short vanilla-3DGS fit of the tiny synthetic scene learns it: the held-out views are rendered
// far better than by the initial cloud, densification adds Gaussians, and the outputs are written.
TEST(FitGaussians, LearnsTheTinySceneAndWritesItsOutputs) {
  const fs::path root = testing::MakeTempDir("fit");
  synthetic::SynthOptions synth;
  synth.preset = "tiny";
  synth.seed = 4;
  synthetic::GenerateSyntheticScene(root / "scene", synth);
  const Dataset d = LoadDataset(root / "scene");

  Config config;
  config.Set("gaussians.densify_from", "50", "test");
  config.Set("gaussians.densify_every", "50", "test");
  config.Set("gaussians.opacity_reset_every", "1000", "test");
  config.Set("gaussians.iterations", "0", "test");
  fs::create_directories(root / "initial");
  const FitGaussiansResult initial = FitGaussians(d, config, root / "initial");
  config.Set("gaussians.iterations", "300", "test");
  fs::create_directories(root / "fit");
  const FitGaussiansResult fit = FitGaussians(d, config, root / "fit");

  ASSERT_EQ(fit.test_psnr.size(), d.test.size());
  EXPECT_GT(fit.mean_test_psnr, initial.mean_test_psnr + 5.0)
      << "initial " << initial.mean_test_psnr << " dB, after 300 steps " << fit.mean_test_psnr;
  EXPECT_GT(fit.mean_test_psnr, 18.0);
  EXPECT_GT(fit.gaussians, static_cast<int>(d.seed_points.size()));

  const GaussianCloud cloud = ReadGaussianPly(root / "fit" / "point_cloud.ply");
  EXPECT_EQ(static_cast<int>(cloud.size()), fit.gaussians);
  EXPECT_EQ(cloud.sh_degree, 3);
  const nlohmann::json metrics =
      nlohmann::json::parse(ReadFileBytes(root / "fit" / "metrics.json"));
  EXPECT_NEAR(metrics["mean_test_psnr"].get<double>(), fit.mean_test_psnr, 1e-9);
  for (const std::string& name : fit.test_views)
    EXPECT_TRUE(fs::exists(root / "fit" / "renders" / (name + ".png")));

  // The PLY read back renders the same picture.
  ParameterStore store;
  GaussianModel::FromCloud(&store, cloud);
  const View& view = d.views[d.test[0]];
  const float white[3] = {1, 1, 1};
  const cv::Mat a = RenderGaussianModel(store, 3, 3, view.camera, view.pose, white);
  const cv::Mat b = ReadRgbImage(root / "fit" / "renders" / (view.name + ".png"))
                        .rgb(cv::Rect(0, 0, a.cols, a.rows));
  EXPECT_LT(cv::norm(a, b, cv::NORM_INF), 1.0 / 255 + 1e-6);
  fs::remove_all(root);
}

TEST(GaussianModel, DensificationClonesSplitsAndPrunes) {
  ParameterStore store;
  // Three Gaussians: small with a large gradient (clone), large with a large gradient (split),
  // and one almost transparent (pruned).
  GaussianModel::Initialize(&store, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}},
                            {{0.5f, 0.5f, 0.5f}, {1, 0, 0}, {0, 1, 0}}, 1);
  TensorView scales = store.Get(GaussianModel::kLogScales);
  for (int k = 0; k < 3; ++k) {
    scales.at(0, k) = std::log(0.001);
    scales.at(1, k) = std::log(0.5);
  }
  store.Get(GaussianModel::kOpacity).at(2, 0) = -10;  // opacity 4.5e-5
  std::mt19937_64 rng(1);
  DensifyOptions options;
  options.scene_extent = 1.0;
  const DensifyResult r = DensifyAndPrune(&store, {1e-3, 1e-3, 0.0}, options, rng);
  EXPECT_EQ(r.cloned, 1);
  EXPECT_EQ(r.split, 1);
  EXPECT_EQ(r.pruned, 2);  // the split source and the transparent one
  EXPECT_EQ(GaussianModel::Count(store), 1 + 1 + 2);
  const TensorView s = store.Get(GaussianModel::kLogScales);
  EXPECT_NEAR(s.at(3, 0), std::log(0.5 / 1.6), 1e-12);  // split children are smaller
  for (const std::string& name : GaussianModel::TensorNames(1))
    EXPECT_EQ(store.Get(name).rows, 4) << name;
  ResetOpacity(&store, {});
  const TensorView o = store.Get(GaussianModel::kOpacity);
  for (int i = 0; i < o.rows; ++i) EXPECT_LE(o.at(i, 0), std::log(0.01 / 0.99) + 1e-12);
}

}  // namespace
}  // namespace sg
