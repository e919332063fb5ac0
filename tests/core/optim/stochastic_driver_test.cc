#include "core/optim/stochastic_driver.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>

#include "core/optim/training_loop.h"
#include "tests/expect_error.h"

namespace sg {
namespace {

using testing::ExpectError;

// y = 0.7 x - 1.3 + 0.25 x^2, sampled exactly: tensors "line" (slope, offset) and "curve".
constexpr double kSlope = 0.7, kOffset = -1.3, kCurve = 0.25;
double Truth(double x) { return kSlope * x + kOffset + kCurve * x * x; }

struct ThreePoints {
  std::array<double, 3> xs;
  template <typename T>
  bool operator()(const T* line, const T* curve, T* r) const {
    for (int k = 0; k < 3; ++k)
      r[k] = line[0] * xs[k] + line[1] + curve[0] * xs[k] * xs[k] - Truth(xs[k]);
    return true;
  }
};

ceres::CostFunction* Points(double x0) {
  return new ceres::AutoDiffCostFunction<ThreePoints, 3, 2, 1>(
      new ThreePoints{{x0, x0 + 0.3, x0 + 0.6}});
}

// Views 0-4: one block of three points each; view 5: two blocks, one behind a Cauchy loss.
void BuildCurve(ceres::Problem&, StochasticDriver& driver) {
  for (int v = 0; v < 5; ++v)
    driver.AddResidualBlock(v, Points(-2.0 + 0.8 * v), nullptr, {"line", "curve"});
  driver.AddResidualBlock(5, Points(0.1), nullptr, {"line", "curve"});
  driver.AddResidualBlock(5, Points(1.1), new ceres::CauchyLoss(0.5), {"line", "curve"});
}

struct CurveFit {
  ParameterStore store;
  Adam adam;
  std::unique_ptr<StochasticDriver> driver;
  explicit CurveFit(AdamSettings settings) : adam(store, settings) {
    store.Add("line", 1, 2, {0.1, 0.2});
    store.AddFilled("curve", 1, 1, -0.4);
    driver = std::make_unique<StochasticDriver>(store, adam, BuildCurve);
  }
  double* line() { return store.Get("line").data; }
  double* curve() { return store.Get("curve").data; }
};

AdamSettings Rate(double lr) {
  AdamSettings s;
  s.lr = ExponentialSchedule::Constant(lr);
  return s;
}

// A run of the training loop without a progress line.
struct QuietRun {
  TrainingLoopOptions options;
  uint64_t seed = 0;
};
QuietRun Quiet(int iterations, uint64_t seed) {
  QuietRun q;
  q.options.iterations = iterations;
  q.options.show_progress = false;
  q.seed = seed;
  return q;
}
TrainingResult RunQuiet(StochasticDriver& driver, const QuietRun& q,
                        const TrainingHooks& hooks = {}) {
  return Train(driver, q.seed, q.options, hooks);
}

TEST(StochasticDriver, ViewGradientIsProblemEvaluateRestrictedToTheView) {
  CurveFit fit(Rate(0.01));
  StochasticDriver& d = *fit.driver;
  EXPECT_EQ(d.Views(), (std::vector<int>{0, 1, 2, 3, 4, 5}));
  for (const int v : d.Views()) {
    ceres::Problem::EvaluateOptions options;
    options.residual_blocks = d.ResidualBlocks(v);
    options.parameter_blocks = {fit.line(), fit.curve()};
    double cost = 0;
    std::vector<double> gradient;
    ASSERT_TRUE(d.problem().Evaluate(options, &cost, nullptr, &gradient, nullptr));
    ASSERT_EQ(gradient.size(), 3u);
    EXPECT_NEAR(d.EvaluateView(v), cost, 1e-12 * std::max(1.0, cost)) << "view " << v;
    const double* g_line = d.Gradient(fit.store.Index("line"));
    const double* g_curve = d.Gradient(fit.store.Index("curve"));
    ASSERT_NE(g_line, nullptr);
    ASSERT_NE(g_curve, nullptr);
    EXPECT_NEAR(g_line[0], gradient[0], 1e-12) << "view " << v;
    EXPECT_NEAR(g_line[1], gradient[1], 1e-12) << "view " << v;
    EXPECT_NEAR(g_curve[0], gradient[2], 1e-12) << "view " << v;
  }
}

// One residual (the form of the scalar view costs): r = line0 line1 + c curve0^2 - 1.
struct Scalar {
  double c;
  template <typename T>
  bool operator()(const T* line, const T* curve, T* r) const {
    r[0] = line[0] * line[1] + c * curve[0] * curve[0] - 1.0;
    return true;
  }
};

ceres::CostFunction* ScalarCost(double c) {
  return new ceres::AutoDiffCostFunction<Scalar, 1, 2, 1>(new Scalar{c});
}

TEST(StochasticDriver, MixedBlockOrdersGiveProblemEvaluateGradients) {
  ParameterStore store;
  store.Add("line", 1, 2, {0.3, -0.8});
  store.Add("curve", 1, 1, {1.7});
  Adam adam(store);
  StochasticDriver d(store, adam, [](ceres::Problem&, StochasticDriver& driver) {
    const std::vector<std::string> both = {"line", "curve"};
    driver.AddResidualBlock(0, ScalarCost(2.0), nullptr, both);  // first, one residual
    driver.AddResidualBlock(0, Points(0.5), nullptr, both);
    driver.AddResidualBlock(1, Points(-0.5), nullptr, both);  // first, three residuals
    driver.AddResidualBlock(1, ScalarCost(0.5), new ceres::HuberLoss(0.1), both);
    driver.AddResidualBlock(2, ScalarCost(1.0), nullptr, both);
    driver.AddResidualBlock(2, ScalarCost(-3.0), new ceres::CauchyLoss(1.0), both);
  });
  for (const bool curve_constant : {false, true}) {
    d.SetConstant("curve", curve_constant);
    for (const int v : d.Views()) {
      ceres::Problem::EvaluateOptions options;
      options.residual_blocks = d.ResidualBlocks(v);
      options.parameter_blocks = {store.Get("line").data};
      if (!curve_constant) options.parameter_blocks.push_back(store.Get("curve").data);
      double cost = 0;
      std::vector<double> gradient;
      ASSERT_TRUE(d.problem().Evaluate(options, &cost, nullptr, &gradient, nullptr));
      EXPECT_NEAR(d.EvaluateView(v), cost, 1e-12 * std::max(1.0, cost)) << "view " << v;
      EXPECT_NEAR(d.Gradient(0)[0], gradient[0], 1e-12) << "view " << v;
      EXPECT_NEAR(d.Gradient(0)[1], gradient[1], 1e-12) << "view " << v;
      if (curve_constant) {
        EXPECT_EQ(d.Gradient(1), nullptr);
      } else {
        EXPECT_NEAR(d.Gradient(1)[0], gradient[2], 1e-12) << "view " << v;
      }
    }
  }
}

TEST(StochasticDriver, StepIsAnAdamStepOnTheViewGradient) {
  CurveFit fit(Rate(0.01));
  const double before[] = {fit.line()[0], fit.line()[1], fit.curve()[0]};
  const double cost = fit.driver->EvaluateView(2);
  const double g[] = {fit.driver->Gradient(0)[0], fit.driver->Gradient(0)[1],
                      fit.driver->Gradient(1)[0]};
  EXPECT_EQ(fit.driver->Step(2), cost);
  // Adam's first step: x -= lr * g / (|g| + eps).
  const double after[] = {fit.line()[0], fit.line()[1], fit.curve()[0]};
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(after[k], before[k] - 0.01 * g[k] / (std::abs(g[k]) + 1e-8), 1e-15) << k;
  EXPECT_EQ(fit.adam.iteration(), 1);
}

TEST(StochasticDriver, TrainingConvergesToTheKnownSolution) {
  AdamSettings s;
  s.lr = {0.05, 1e-4, 0, 1.0, 4000};
  CurveFit fit(s);
  const TrainingResult r = RunQuiet(*fit.driver, Quiet(4000, 1));
  EXPECT_EQ(r.iterations, 4000);
  EXPECT_NEAR(fit.line()[0], kSlope, 1e-3);
  EXPECT_NEAR(fit.line()[1], kOffset, 1e-3);
  EXPECT_NEAR(fit.curve()[0], kCurve, 1e-3);
  EXPECT_LT(r.ema_loss, 1e-6);
}

TEST(StochasticDriver, ConstantTensorsGetNoJacobianNoGradientNoUpdate) {
  CurveFit fit(Rate(0.05));
  StochasticDriver& d = *fit.driver;
  d.SetConstant("curve");
  EXPECT_TRUE(d.IsConstant("curve"));
  const double curve = fit.curve()[0];
  const double line = fit.line()[0];
  d.EvaluateView(5);
  EXPECT_EQ(d.Gradient(fit.store.Index("curve")), nullptr);
  ceres::Problem::EvaluateOptions options;
  options.residual_blocks = d.ResidualBlocks(5);
  options.parameter_blocks = {fit.line()};
  std::vector<double> gradient;
  ASSERT_TRUE(d.problem().Evaluate(options, nullptr, nullptr, &gradient, nullptr));
  EXPECT_NEAR(d.Gradient(fit.store.Index("line"))[0], gradient[0], 1e-12);
  EXPECT_NEAR(d.Gradient(fit.store.Index("line"))[1], gradient[1], 1e-12);

  RunQuiet(d, Quiet(50, 3));
  EXPECT_EQ(fit.curve()[0], curve);
  EXPECT_NE(fit.line()[0], line);
  EXPECT_EQ(fit.adam.StepCount(fit.store.Index("curve")), 0);
  d.Rebuild();  // constness survives rebuilds
  EXPECT_TRUE(d.problem().IsParameterBlockConstant(fit.curve()));
  d.SetConstant("curve", false);
  d.Step(0);
  EXPECT_NE(fit.curve()[0], curve);
}

TEST(StochasticDriver, SameSeedSameRunOtherSeedOtherRun) {
  CurveFit a(Rate(0.02)), b(Rate(0.02)), c(Rate(0.02));
  const TrainingResult ra = RunQuiet(*a.driver, Quiet(300, 7));
  const TrainingResult rb = RunQuiet(*b.driver, Quiet(300, 7));
  RunQuiet(*c.driver, Quiet(300, 8));
  EXPECT_EQ(ra.ema_loss, rb.ema_loss);
  for (int k = 0; k < 2; ++k) EXPECT_EQ(a.line()[k], b.line()[k]);
  EXPECT_EQ(a.curve()[0], b.curve()[0]);
  EXPECT_NE(a.line()[0], c.line()[0]);
}

TEST(StochasticDriver, ViewSamplerIsUniformAndSeeded) {
  const std::vector<int> views = {3, 10, 11, 40};
  ViewSampler s1(5), s2(5);
  std::map<int, int> counts;
  for (int i = 0; i < 40000; ++i) {
    const int v = s1.Next(views);
    ASSERT_EQ(v, s2.Next(views));
    ++counts[v];
  }
  ASSERT_EQ(counts.size(), 4u);
  for (const auto& [view, count] : counts) EXPECT_NEAR(count, 10000, 400) << view;
  ExpectError([&] { s1.Next({}); }, "no views");
}

// Pulls every row of "points" towards (id, -id) of its row identity, with weight view + 1.
class PullCost final : public ceres::CostFunction {
 public:
  PullCost(std::vector<double> target, double weight)
      : target_(std::move(target)), weight_(weight) {
    set_num_residuals(static_cast<int>(target_.size()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(target_.size()));
  }
  bool Evaluate(const double* const* p, double* r, double** jacobians) const override {
    const int n = static_cast<int>(target_.size());
    for (int i = 0; i < n; ++i) r[i] = weight_ * (p[0][i] - target_[i]);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      std::fill(jacobians[0], jacobians[0] + n * n, 0.0);
      for (int i = 0; i < n; ++i) jacobians[0][i * n + i] = weight_;
    }
    return true;
  }

 private:
  std::vector<double> target_;
  double weight_;
};

struct PullFit {
  ParameterStore store;
  Adam adam;
  std::vector<int> ids = {0, 1, 2, 3};
  int builds = 0;
  std::unique_ptr<StochasticDriver> driver;
  explicit PullFit(AdamSettings settings) : adam(store, settings) {
    store.AddFilled("points", 4, 2, 0.0);
    driver = std::make_unique<StochasticDriver>(
        store, adam, [this](ceres::Problem&, StochasticDriver& d) {
          ++builds;
          std::vector<double> target;
          for (const int id : ids) target.insert(target.end(), {1.0 * id, -1.0 * id});
          for (int v = 0; v < 3; ++v)
            d.AddResidualBlock(v, new PullCost(target, v + 1.0), nullptr, {"points"});
        });
  }
  void ExpectConverged(double tolerance) {
    const TensorView p = store.Get("points");
    ASSERT_EQ(p.rows, static_cast<int>(ids.size()));
    for (int i = 0; i < p.rows; ++i) {
      EXPECT_NEAR(p.at(i, 0), ids[i], tolerance) << "row " << i;
      EXPECT_NEAR(p.at(i, 1), -ids[i], tolerance) << "row " << i;
    }
  }
};

AdamSettings Decaying(int steps) {
  AdamSettings s;
  s.lr = {0.1, 1e-4, 0, 1.0, steps};
  return s;
}

TEST(StochasticDriver, RebuildAfterKeepAndAppendRowsKeepsTraining) {
  PullFit fit(Decaying(3000));
  RunQuiet(*fit.driver, Quiet(200, 1));
  fit.store.KeepRows("points", {3, 1, 0});
  fit.store.AppendRows("points", std::vector<double>{0, 0, 0, 0});
  fit.ids = {3, 1, 0, 4, 5};
  ExpectError([&] { fit.driver->Step(0); }, "layout changed", "Rebuild()");
  fit.driver->Rebuild();
  EXPECT_EQ(fit.builds, 2);
  EXPECT_EQ(fit.driver->problem().NumParameters(), 10);
  RunQuiet(*fit.driver, Quiet(2800, 2));
  fit.ExpectConverged(1e-2);
}

TEST(StochasticDriver, TheLoopRebuildsWhenAfterStepDensifies) {
  PullFit fit(Decaying(3000));
  std::vector<int> calls;
  TrainingHooks hooks;
  hooks.after_step = [&](int64_t iteration, int) {
    if (iteration % 500 != 0) return;
    calls.push_back(static_cast<int>(iteration));
    if (iteration == 500) {
      fit.store.AppendRows("points", std::vector<double>{0.5, 0.5});
      fit.ids.push_back(6);
    }
  };
  RunQuiet(*fit.driver, Quiet(3000, 4), hooks);
  EXPECT_EQ(calls, (std::vector<int>{500, 1000, 1500, 2000, 2500, 3000}));
  EXPECT_EQ(fit.builds, 2);
  fit.ExpectConverged(1e-2);
}

TEST(StochasticDriver, ProgressLineShowsLossAndMetric) {
  CurveFit fit(Rate(0.01));
  QuietRun q = Quiet(50, 1);
  q.options.stage = "fit";
  q.options.show_progress = true;
  TrainingHooks hooks;
  hooks.detail = [] { return std::string("PSNR 12.50"); };
  ::testing::internal::CaptureStderr();
  RunQuiet(*fit.driver, q, hooks);
  const std::string out = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(out.find("fit 50/50"), std::string::npos) << out;
  EXPECT_NE(out.find("loss "), std::string::npos) << out;
  EXPECT_NE(out.find("PSNR 12.50"), std::string::npos) << out;
}

TEST(StochasticDriver, Errors) {
  CurveFit fit(Rate(0.01));
  ExpectError([&] { fit.driver->Step(17); }, "view 17", "no such view");
  ExpectError(
      [&] {
        fit.driver->AddResidualBlock(0, Points(0.0), nullptr, {"curve", "line"});
      },
      "parameter block 0 has size 2 but tensor 'curve' has 1");
  ExpectError([&] { fit.driver->SetConstant("colour"); }, "unknown tensor 'colour'");

  ParameterStore store;
  store.AddFilled("line", 1, 2, 0.0);
  store.AddFilled("curve", 1, 1, 0.0);
  Adam adam(store);
  StochasticDriver with_manifold(store, adam, [](ceres::Problem& problem, StochasticDriver& d) {
    BuildCurve(problem, d);
    problem.SetManifold(d.store().Get("line").data, new ceres::SubsetManifold(2, {1}));
  });
  ExpectError([&] { with_manifold.Step(0); }, "'line' has a manifold");

  double outside = 0.0;
  StochasticDriver foreign(store, adam, [&outside](ceres::Problem& problem, StochasticDriver& d) {
    d.AssignToView(0,
                   problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ThreePoints, 3, 2, 1>(
                                                new ThreePoints{{0.0, 1.0, 2.0}}),
                                            nullptr, d.store().Get("line").data, &outside));
  });
  ExpectError([&] { foreign.Step(0); }, "not a tensor of the parameter store");

  bool fail = false;
  StochasticDriver flaky(store, adam, [&fail](ceres::Problem& problem, StochasticDriver& d) {
    BuildCurve(problem, d);
    if (fail) throw Error("build", "scene missing");
  });
  fail = true;
  ExpectError([&] { flaky.Rebuild(); }, "scene missing");
  ExpectError([&] { flaky.Step(0); }, "not built");
  fail = false;
  flaky.Rebuild();
  EXPECT_GT(flaky.Step(0), 0.0);
}

}  // namespace
}  // namespace sg
