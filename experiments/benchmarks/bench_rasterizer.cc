// The rasterizer on its comparison scene: N random Gaussians with means
// uniform in [-1,1] x [-1,1] x [3,5] in camera coordinates, log-scales log(0.02) + 0.3 N(0,1),
// random unit quaternions, opacity sigmoid(0.1), fov_x 0.6911, square images; RGB from SH degree 3
// (3 channels) or plain feature channels (35, 512); an L1 loss against a random image drives the
// backward. Arguments: Gaussians, image side, channels, threads.
//   build/bench/bench_rasterizer --benchmark_filter='100000/400/3'
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>
#include <vector>

#include "experiments/benchmarks/bench_main.h"
#include "rasterizer/rasterizer.h"
#include "rasterizer/spherical_harmonics.h"

namespace sg::raster {
namespace {

struct ComparisonScene {
  RasterCamera camera;
  int channels;
  // On huge pages, as the callers in the project keep the rasterizer's inputs.
  HugeVector<float> means, log_scales, rotations, logits, sh, values;
  std::vector<float> target;

  ComparisonScene(int n, int side, int channels_) : channels(channels_) {
    std::mt19937 rng(42);
    std::uniform_real_distribution<float> u(-1, 1), depth(3, 5), unit(0, 1);
    std::normal_distribution<float> normal(0, 1);
    camera.width = camera.height = side;
    camera.fx = camera.fy = 0.5f * side / std::tan(0.5f * 0.6911f);
    camera.cx = camera.cy = 0.5f * side;
    for (int i = 0; i < n; ++i) {
      means.insert(means.end(), {u(rng), u(rng), depth(rng)});  // camera = world
      for (int k = 0; k < 3; ++k) log_scales.push_back(std::log(0.02f) + 0.3f * normal(rng));
      float q[4], norm = 0;
      for (float& v : q) {
        v = normal(rng);
        norm += v * v;
      }
      for (float v : q) rotations.push_back(v / std::sqrt(norm));
      logits.push_back(0.1f);
    }
    if (channels == 3) {
      sh.resize(static_cast<size_t>(n) * 16 * 3);
      for (float& v : sh) v = 0.3f * normal(rng);
      values.resize(static_cast<size_t>(n) * 3);
    } else {
      values.resize(static_cast<size_t>(n) * channels);
      for (float& v : values) v = unit(rng);
    }
    target.resize(static_cast<size_t>(channels) * side * side);
    for (float& v : target) v = unit(rng);
  }
  GaussianInputs Inputs() const {
    return {static_cast<int>(logits.size()),
            channels,
            means.data(),
            log_scales.data(),
            rotations.data(),
            logits.data(),
            values.data()};
  }
  ShInputs Sh() const {
    return {static_cast<int>(logits.size()), 3, 3, sh.data(), means.data(), {0, 0, 0}};
  }
};

void Run(benchmark::State& state, bool backward_pass) {
  const int n = static_cast<int>(state.range(0)), side = static_cast<int>(state.range(1));
  const int channels = static_cast<int>(state.range(2)), threads = static_cast<int>(state.range(3));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  ComparisonScene scene(n, side, channels);
  Rasterizer rasterizer;
  RenderOutput out;
  GaussianGradients grads;
  std::vector<float> grad_image(scene.target.size()), d_sh(scene.sh.size()),
      d_means(scene.means.size());
  PhaseTimes forward, backward;  // summed over the iterations
  auto add = [](const PhaseTimes& t, PhaseTimes* sum) {
    sum->project += t.project;
    sum->sort += t.sort;
    sum->bin += t.bin;
    sum->blend += t.blend;
    sum->sum += t.sum;
  };
  for (auto _ : state) {
    if (channels == 3) EvaluateSh(scene.Sh(), scene.values.data());
    rasterizer.Forward(scene.camera, scene.Inputs(), {}, &out);
    add(rasterizer.stats().forward, &forward);
    if (!backward_pass) continue;
    const float inv = 1.0f / static_cast<float>(out.image.size());
    for (size_t k = 0; k < out.image.size(); ++k)
      grad_image[k] = out.image[k] > scene.target[k] ? inv : -inv;
    rasterizer.Backward(grad_image.data(), nullptr, nullptr, &grads);
    add(rasterizer.stats().backward, &backward);
    if (channels == 3) {
      EvaluateShBackward(scene.Sh(), grads.values.data(), d_sh.data(), grads.means.data());
    }
    benchmark::DoNotOptimize(grads.means.data());
  }
  const RenderStats& s = rasterizer.stats();
  state.counters["pairs"] = static_cast<double>(s.tile_pairs);
  state.counters["evals"] = static_cast<double>(s.evaluations);
  state.counters["evals/s"] = benchmark::Counter(static_cast<double>(s.evaluations),
                                                 benchmark::Counter::kIsIterationInvariantRate);
  // Milliseconds per iteration in each phase (f: forward, b: backward).
  auto phase = [&](const char* name, double total_ms) {
    state.counters[name] = benchmark::Counter(total_ms, benchmark::Counter::kAvgIterations);
  };
  phase("f_project", forward.project);
  phase("f_sort", forward.sort);
  phase("f_bin", forward.bin);
  phase("f_blend", forward.blend);
  if (backward_pass) {
    phase("b_blend", backward.blend);
    phase("b_sum", backward.sum);
    phase("b_project", backward.project);
  }
}

void BM_Forward(benchmark::State& state) { Run(state, false); }
void BM_ForwardBackward(benchmark::State& state) { Run(state, true); }

void Grid(benchmark::internal::Benchmark* b) {
  for (int n : {10000, 100000, 1000000})
    for (int side : {128, 400, 800})
      for (int channels : {3, 35, 512}) {
        if (static_cast<double>(n) * channels > 1e8) continue;  // inputs alone would exceed 400 MB
        for (int threads : {1, 2}) b->Args({n, side, channels, threads});
      }
  b->ArgNames({"gaussians", "side", "channels", "threads"})->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_Forward)->Apply(Grid);
BENCHMARK(BM_ForwardBackward)->Apply(Grid);

}  // namespace
}  // namespace sg::raster

SG_BENCHMARK_MAIN()
