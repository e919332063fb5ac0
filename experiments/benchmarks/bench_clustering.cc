// How stage-2 clustering time grows with the number of anchors: every method on random anchors
// (uniform positions, normal 32-d geometry and 16-d segmentation features, as the demo's
// plus_instance inputs), S = 1000 SuperGs. `learned` runs stage2.iterations = 50 steps on batches
// of 2048 anchors: its steps cost the same at any N, so what grows is the initialisation (farthest
// point sampling, neighbour search) and the final assignment of every anchor. `learned_all` takes
// 5 steps on all anchors (the demo config's stage2.anchor_batch = 0), `learned_none` none: their
// difference / 5 is the cost of one all-anchor step.
//   build/bench/bench_clustering --benchmark_filter='learned'
#include <benchmark/benchmark.h>

#include <random>

#include "clustering/clustering_method.h"
#include "core/config/config.h"
#include "experiments/benchmarks/bench_main.h"

namespace sg {
namespace {

AnchorFeatures RandomAnchors(int n) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0, 1);
  std::normal_distribution<float> g(0, 1);
  AnchorFeatures a;
  a.positions.resize(n, 3);
  a.geometry.resize(n, 32);
  a.segmentation.resize(n, 16);
  for (Eigen::Index k = 0; k < a.positions.size(); ++k) a.positions.data()[k] = u(rng);
  for (Eigen::Index k = 0; k < a.geometry.size(); ++k) a.geometry.data()[k] = g(rng);
  for (Eigen::Index k = 0; k < a.segmentation.size(); ++k) a.segmentation.data()[k] = g(rng);
  return a;
}

void BM_Cluster(benchmark::State& state, const std::string& method, const char* steps = "50",
                const char* batch = "2048") {
  const AnchorFeatures anchors = RandomAnchors(static_cast<int>(state.range(0)));
  Config config;
  config.Set("stage2.iterations", steps, "bench");
  config.Set("stage2.anchor_batch", batch, "bench");
  for (auto _ : state) {
    std::unique_ptr<ClusteringMethod> m = ClusteringMethods().Require(method, "bench")(config);
    const SuperGAssignment a = m->Cluster(anchors, 1000);
    benchmark::DoNotOptimize(a.num_superg);
  }
  state.counters["anchors"] = static_cast<double>(state.range(0));
}

BENCHMARK_CAPTURE(BM_Cluster, learned, std::string("learned"))
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_Cluster, learned_all, std::string("learned"), "5", "0")
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_Cluster, learned_none, std::string("learned"), "0", "0")
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_Cluster, kmeans, std::string("kmeans"))
    ->Arg(10000)
    ->Arg(100000)
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_Cluster, vccs, std::string("vccs"))
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace sg

SG_BENCHMARK_MAIN()
