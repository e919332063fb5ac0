// How the stage-3 registration solve grows with the supervised pixel count and the SuperG count
// S. The weights are synthetic but shaped like a scene's: SuperGs on a sqrt(S) x sqrt(S) layout
// of the image plane, views of 200 x 100 pixels scanning it, each pixel blending the 4 x 4 nearest
// (16 entries, the demo has 15), views of 20k pixels with 30 masks each. The counters give A's and
// the factor's non-zeros and the solver's memory.
//   build/bench/bench_registration
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "experiments/benchmarks/bench_main.h"
#include "experiments/language/registration_language.h"

namespace sg {
namespace {

LanguageProblem SyntheticProblem(int superg, long long pixels) {
  constexpr int kPixelsPerView = 20000, kMasks = 30, kDim = 512, kSide = 4;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 1);
  std::normal_distribution<float> g(0, 1);
  LanguageProblem p;
  p.num_superg = superg;
  p.feature_dim = kDim;
  p.centres = RowMatrix<float>::Zero(superg, 3);
  const int grid = static_cast<int>(std::ceil(std::sqrt(double(superg))));
  for (long long done = 0; done < pixels; done += kPixelsPerView) {
    LanguageViewTargets v;
    v.weights.width = kPixelsPerView;
    v.weights.height = 1;
    v.weights.num_superg = superg;
    v.targets.resize(kMasks, kDim);
    for (int m = 0; m < kMasks; ++m) {
      for (int c = 0; c < kDim; ++c) v.targets(m, c) = g(rng);
      v.targets.row(m).normalize();
    }
    for (int r = 0; r < kPixelsPerView; ++r) {
      // A 200 x 100 image scanning the layout row by row, as a rendered view does.
      const int x0 = (r % 200) * (grid - kSide + 1) / 200,
                y0 = (r / 200) * (grid - kSide + 1) / 100;
      float total = 0;
      const size_t first = v.weights.superg.size();
      for (int dy = 0; dy < kSide; ++dy)
        for (int dx = 0; dx < kSide; ++dx) {
          const int j = (y0 + dy) * grid + x0 + dx;
          if (j >= superg) continue;
          v.weights.superg.push_back(j);
          v.weights.weight.push_back(u(rng) + 0.01f);
          total += v.weights.weight.back();
        }
      for (size_t k = first; k < v.weights.weight.size(); ++k) v.weights.weight[k] *= 0.95f / total;
      v.weights.pixels.push_back(r);
      v.weights.offsets.push_back(static_cast<uint32_t>(v.weights.superg.size()));
      v.target_of_row.push_back(static_cast<int32_t>(u(rng) * kMasks) % kMasks);
    }
    p.views.push_back(std::move(v));
  }
  return p;
}

void BM_Register(benchmark::State& state) {
  const int superg = static_cast<int>(state.range(0));
  const LanguageProblem problem = SyntheticProblem(superg, state.range(1));
  RegistrationStats stats;
  for (auto _ : state) benchmark::DoNotOptimize(RegisterFeatures(problem, 1e-3, &stats).data());
  state.counters["superg"] = superg;
  state.counters["pixels"] = static_cast<double>(stats.supervised_pixels);
  state.counters["gram_nnz"] = static_cast<double>(stats.gram_nonzeros);
  state.counters["factor_nnz"] = stats.factor_nonzeros;
  state.counters["assemble_s"] = stats.assemble_seconds;
  state.counters["factor_s"] = stats.factor_seconds;
  state.counters["solve_s"] = stats.solve_seconds;
  state.counters["solver_MB"] = stats.bytes / 1e6;
}

// S at the demo's pixel count, then the pixel count at the demo's S.
BENCHMARK(BM_Register)
    ->Args({250, 760000})
    ->Args({1000, 760000})
    ->Args({4000, 760000})
    ->Args({1000, 190000})
    ->Args({1000, 380000})
    ->Args({1000, 1520000})
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace sg

SG_BENCHMARK_MAIN()
