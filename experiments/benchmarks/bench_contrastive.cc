// The prototype contrast of L_Ins and L_Hier (losses/kernels/contrastive.h) at LERF-OVS size:
// 986x728 pixels of 16-d features in G groups (square patches), with levels from a correlation of
// groups sharing masks in blocks of 8 (as parts of one object), value and gradient, float.
//   build/bench/bench_contrastive
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "experiments/benchmarks/bench_main.h"
#include "losses/kernels/contrastive.h"

namespace sg {
namespace {

void BM_Contrastive(benchmark::State& state) {
  const int W = 986, H = 728, D = 16, G = static_cast<int>(state.range(0));
  const int pixels = W * H;
  const bool hierarchical = state.range(1) != 0;
  const double fraction = state.range(2) / 100.0;
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0, 1);
  std::vector<float> f(static_cast<size_t>(D) * pixels), gradient(f.size());
  for (float& v : f) v = n(rng);
  // Groups: a grid of cells, about G of them, 10% of pixels unlabelled.
  const int side = static_cast<int>(std::sqrt(double(G)));
  std::vector<int32_t> group(pixels);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      group[y * W + x] = (x + y) % 10 == 0 ? -1 : (y * side / H) * side + x * side / W;
  const int groups = side * side;
  ContrastiveGroups g;
  g.group_of_pixel = group.data();
  g.num_groups = groups;
  if (hierarchical) {
    Eigen::MatrixXi correlation = Eigen::MatrixXi::Zero(groups, groups);
    for (int p = 0; p < groups; ++p)
      for (int q = 0; q < groups; ++q)
        if (p / 8 == q / 8) correlation(p, q) = p == q ? 3 : 1 + (p % 2 == q % 2);
    g.levels = CorrelationLevels(correlation);
  } else {
    g.levels = SingleLevels(groups);
  }
  g.sample.fraction = fraction;
  for (auto _ : state) {
    std::fill(gradient.begin(), gradient.end(), 0.0f);
    benchmark::DoNotOptimize(ContrastiveLoss(f.data(), D, pixels, g, 1.0, gradient.data()));
  }
  state.counters["groups"] = groups;
}

// (groups, hierarchical, percent of pixels sampled)
BENCHMARK(BM_Contrastive)
    ->ArgNames({"groups", "hier", "percent"})
    ->Args({144, 1, 100})
    ->Args({144, 0, 100})
    ->Args({144, 1, 9})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace sg

SG_BENCHMARK_MAIN()
