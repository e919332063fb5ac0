// The cost of evaluating one view's residual block (docs/architecture.md, "How Ceres is used"), at
// 1M doubles rather than 10M: a scalar view cost L = 1/2 |x - c_view|^2 over 10 tensors of 100k
// doubles, as one residual r = sqrt(2L + eps) with Jacobian (x - c) / r. The problem holds four
// such views. Compared: Problem::Evaluate restricted to that one residual block,
// EvaluateResidualBlockAssumingParametersUnchanged, the driver's direct evaluation (and a full
// step with Adam; Adam alone), and the cost function's Evaluate alone.
#include <benchmark/benchmark.h>
#include <ceres/cost_function.h>
#include <ceres/problem.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/optim/stochastic_driver.h"
#include "experiments/benchmarks/bench_main.h"

namespace sg {
namespace {

constexpr int kTensors = 10;
constexpr int kTensorSize = 100000;
constexpr int kViews = 4;

class ScalarViewCost final : public ceres::CostFunction {
 public:
  explicit ScalarViewCost(double centre) : centre_(centre) {
    set_num_residuals(1);
    for (int j = 0; j < kTensors; ++j) mutable_parameter_block_sizes()->push_back(kTensorSize);
  }
  bool Evaluate(const double* const* x, double* r, double** jacobians) const override {
    double loss = 0.0;
    for (int j = 0; j < kTensors; ++j)
      for (int k = 0; k < kTensorSize; ++k) loss += 0.5 * (x[j][k] - centre_) * (x[j][k] - centre_);
    r[0] = std::sqrt(2.0 * loss + 1e-12);
    if (jacobians == nullptr) return true;
    const double inverse = 1.0 / r[0];
    for (int j = 0; j < kTensors; ++j) {
      if (jacobians[j] == nullptr) continue;
      for (int k = 0; k < kTensorSize; ++k) jacobians[j][k] = (x[j][k] - centre_) * inverse;
    }
    return true;
  }

 private:
  double centre_;
};

struct Fixture {
  ParameterStore store;
  Adam adam{store};
  std::unique_ptr<StochasticDriver> driver;
  std::vector<std::string> names;
  Fixture() {
    for (int j = 0; j < kTensors; ++j) {
      names.push_back("t" + std::to_string(j));
      std::vector<double> values(kTensorSize);
      for (int k = 0; k < kTensorSize; ++k) values[k] = std::sin(0.001 * k + j);
      store.Add(names.back(), kTensorSize / 2, 2, values);
    }
    driver = std::make_unique<StochasticDriver>(
        store, adam, [this](ceres::Problem&, StochasticDriver& d) {
          for (int v = 0; v < kViews; ++v)
            d.AddResidualBlock(v, new ScalarViewCost(0.1 * v), nullptr, names);
        });
  }
  ceres::ResidualBlockId Block() const { return driver->ResidualBlocks(0)[0]; }
};

Fixture& Get() {
  static Fixture fixture;
  return fixture;
}

void BM_ProblemEvaluateOneBlock(benchmark::State& state) {
  Fixture& f = Get();
  ceres::Problem::EvaluateOptions options;
  options.residual_blocks = {f.Block()};
  std::vector<double> gradient;
  double cost = 0;
  for (auto _ : state) {
    f.driver->problem().Evaluate(options, &cost, nullptr, &gradient, nullptr);
    benchmark::DoNotOptimize(cost);
  }
}

void BM_EvaluateResidualBlockAssumingParametersUnchanged(benchmark::State& state) {
  Fixture& f = Get();
  std::vector<std::vector<double>> storage(kTensors, std::vector<double>(kTensorSize));
  std::vector<double*> jacobians;
  for (auto& s : storage) jacobians.push_back(s.data());
  double cost = 0, residual = 0;
  for (auto _ : state) {
    f.driver->problem().EvaluateResidualBlockAssumingParametersUnchanged(
        f.Block(), true, &cost, &residual, jacobians.data());
    benchmark::DoNotOptimize(cost);
  }
}

void BM_DriverEvaluateView(benchmark::State& state) {
  Fixture& f = Get();
  for (auto _ : state) benchmark::DoNotOptimize(f.driver->EvaluateView(0));
}

void BM_DriverStepWithAdam(benchmark::State& state) {
  Fixture& f = Get();
  for (auto _ : state) benchmark::DoNotOptimize(f.driver->Step(0));
}

void BM_AdamStepAlone(benchmark::State& state) {
  Fixture& f = Get();
  std::vector<std::vector<double>> storage(kTensors, std::vector<double>(kTensorSize, 1e-3));
  std::vector<const double*> gradients;
  for (const auto& s : storage) gradients.push_back(s.data());
  for (auto _ : state) f.adam.Step(gradients);
}

void BM_CostFunctionAlone(benchmark::State& state) {
  Fixture& f = Get();
  const ceres::CostFunction* cost = f.driver->problem().GetCostFunctionForResidualBlock(f.Block());
  std::vector<double*> parameters;
  f.driver->problem().GetParameterBlocksForResidualBlock(f.Block(), &parameters);
  std::vector<std::vector<double>> storage(kTensors, std::vector<double>(kTensorSize));
  std::vector<double*> jacobians;
  for (auto& s : storage) jacobians.push_back(s.data());
  double residual = 0;
  for (auto _ : state) {
    cost->Evaluate(parameters.data(), &residual, jacobians.data());
    benchmark::DoNotOptimize(residual);
  }
}

BENCHMARK(BM_ProblemEvaluateOneBlock)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EvaluateResidualBlockAssumingParametersUnchanged)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DriverEvaluateView)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DriverStepWithAdam)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AdamStepAlone)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CostFunctionAlone)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace sg

SG_BENCHMARK_MAIN()
