// Speed of the 3DGS photometric loss (0.8 L1 + 0.2 D-SSIM) with its gradient, as one training step
// computes it, at lego's 400x400 and at 800x800, on one and two TBB threads.
#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <random>
#include <vector>

#include "experiments/benchmarks/bench_main.h"
#include "losses/kernels/image_losses.h"

namespace sg {
namespace {

struct Pair {
  std::vector<float> rendered, target;
  int side = 0;
  explicit Pair(int s) : rendered(3 * s * s), target(3 * s * s), side(s) {
    std::mt19937 rng(1);
    std::normal_distribution<float> noise(0.0f, 0.05f);
    for (int c = 0; c < 3; ++c)
      for (int i = 0; i < s; ++i)
        for (int j = 0; j < s; ++j) {
          const size_t k = (size_t(c) * s + i) * s + j;
          target[k] = 0.5f + 0.4f * std::sin(0.05f * i + c) * std::cos(0.07f * j);
          rendered[k] = target[k] + noise(rng);
        }
  }
  PlanarImage view(const std::vector<float>& v) const { return {v.data(), 3, side, side}; }
};

const Pair& Get(int side) {
  static const Pair small(400), large(800);
  return side == 400 ? small : large;
}

void BM_PhotometricWithGradient(benchmark::State& state) {
  const Pair& p = Get(static_cast<int>(state.range(0)));
  tbb::task_arena arena(static_cast<int>(state.range(1)));
  std::vector<float> gradient;
  for (auto _ : state) {
    arena.execute([&] {
      benchmark::DoNotOptimize(
          PhotometricLoss(p.view(p.rendered), p.view(p.target), {}, &gradient));
    });
    benchmark::ClobberMemory();
  }
  state.counters["pixels/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * p.side * p.side, benchmark::Counter::kIsRate);
}

void BM_PhotometricValue(benchmark::State& state) {
  const Pair& p = Get(static_cast<int>(state.range(0)));
  tbb::task_arena arena(static_cast<int>(state.range(1)));
  for (auto _ : state) {
    arena.execute(
        [&] { benchmark::DoNotOptimize(PhotometricLoss(p.view(p.rendered), p.view(p.target))); });
  }
}

BENCHMARK(BM_PhotometricWithGradient)
    ->ArgNames({"side", "threads"})
    ->ArgsProduct({{400, 800}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_PhotometricValue)
    ->ArgNames({"side", "threads"})
    ->ArgsProduct({{400, 800}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace sg

SG_BENCHMARK_MAIN()
