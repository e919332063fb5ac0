// Stage-1 anchor decoding (NeuralGaussianDecoder::Decode) and its backward at LERF-OVS sizes:
// N random anchors with the default decoders (k = 10, 32-d features, hidden 32, 16-d g and h, the
// segmentation field on) in front of a 986 x 728 camera, most of them in its frustum and about
// half their slots drawn. Arguments: anchors, threads. Each Decode starts from a fresh decoder and
// output, as every training step does (Stage1ViewCost renders into a new Stage1Render).
//   build/bench/bench_decoder --benchmark_repetitions=3
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "core/model/anchor_model.h"
#include "core/model/neural_gaussians.h"
#include "core/model/stage1_renderer.h"
#include "experiments/benchmarks/bench_main.h"

namespace sg {
namespace {

struct Scene {
  raster::RasterCamera camera;
  AnchorModelOptions sizes;
  ParameterStore store;
  std::vector<const double*> parameters;

  explicit Scene(int n) {
    camera.width = 986;
    camera.height = 728;
    camera.fx = camera.fy = 800;
    camera.cx = 493;
    camera.cy = 364;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1, 1), depth(2, 8);
    std::normal_distribution<double> g(0, 1);
    // Points in a frustum slightly wider than the camera's (about 10% of the anchors fall out).
    std::vector<Eigen::Vector3f> points;
    for (int i = 0; i < n; ++i) {
      const double z = depth(rng);
      points.emplace_back(float(0.68 * z * u(rng)), float(0.5 * z * u(rng)), float(z));
    }
    sizes.voxel_size = 1e-4;  // one anchor per point
    AnchorModel::Initialize(&store, points, sizes, rng);
    auto randomise = [&](const char* name, double mean, double spread) {
      const TensorView t = store.Get(name);
      for (int64_t k = 0; k < t.size(); ++k) t.data[k] = mean + spread * g(rng);
    };
    randomise(AnchorModel::kOffsets, 0.0, 1.0);
    randomise(AnchorModel::kFeature, 0.0, 1.0);
    randomise(AnchorModel::kScaling, std::log(0.01), 0.3);
    randomise(AnchorModel::kSegmentation, 0.0, 0.3);
    parameters = Stage1Parameters(store);
  }
};

Scene& SceneOf(int n) {
  static std::map<int, std::unique_ptr<Scene>> scenes;
  auto& s = scenes[n];
  if (!s) s = std::make_unique<Scene>(n);
  return *s;
}

void BM_Decode(benchmark::State& state) {
  Scene& s = SceneOf(static_cast<int>(state.range(0)));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(state.range(1)));
  int gaussians = 0, visible = 0;
  for (auto _ : state) {
    NeuralGaussianDecoder<float> decoder;
    NeuralGaussians<float> g;
    decoder.Decode(s.sizes, AnchorModel::Count(s.store), s.parameters.data(), s.camera, true, &g);
    gaussians = g.count;
    visible = static_cast<int>(decoder.visible_anchors().size());
    benchmark::DoNotOptimize(g.values.data());
  }
  state.counters["gaussians"] = gaussians;
  state.counters["visible"] = visible;
}

void BM_Backward(benchmark::State& state) {
  Scene& s = SceneOf(static_cast<int>(state.range(0)));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(state.range(1)));
  NeuralGaussianDecoder<float> decoder;
  NeuralGaussians<float> g;
  decoder.Decode(s.sizes, AnchorModel::Count(s.store), s.parameters.data(), s.camera, true, &g);
  // Random upstream gradients of every Gaussian attribute.
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0, 1e-3f);
  auto random = [&](size_t size) {
    std::vector<float> v(size);
    for (float& x : v) x = n(rng);
    return v;
  };
  const size_t count = size_t(g.count);
  const std::vector<float> means = random(3 * count), log_scales = random(3 * count),
                           rotations = random(4 * count), opacity = random(count),
                           values = random(size_t(g.channels) * count);
  std::vector<std::vector<double>> blocks;
  std::vector<double*> gradients;
  for (const std::string& name : AnchorModel::TensorNames())
    blocks.emplace_back(size_t(s.store.Get(name).size()));
  for (std::vector<double>& b : blocks) gradients.push_back(b.data());
  for (auto _ : state) {
    decoder.Backward(
        {means.data(), log_scales.data(), rotations.data(), opacity.data(), values.data()},
        gradients.data());
    benchmark::DoNotOptimize(gradients[kFeatureBlock][0]);
  }
  state.counters["gaussians"] = g.count;
}

void Args(benchmark::internal::Benchmark* b) {
  for (int n : {10000, 100000})
    for (int t : {1, 2}) b->Args({n, t});
  b->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);
}

BENCHMARK(BM_Decode)->Apply(Args);
BENCHMARK(BM_Backward)->Apply(Args);

}  // namespace
}  // namespace sg

SG_BENCHMARK_MAIN()
