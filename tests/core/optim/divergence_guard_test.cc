#include "core/optim/divergence_guard.h"

#include <ceres/cost_function.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>

#include "core/optim/stochastic_driver.h"
#include "core/optim/training_loop.h"
#include "tests/expect_error.h"

namespace sg {
namespace {

// r = x - target on one 3-vector, with a NaN residual (and gradient) on chosen evaluations.
class FlakyPull final : public ceres::CostFunction {
 public:
  FlakyPull(std::set<int> nan_calls, int nan_from, int* calls)
      : nan_calls_(std::move(nan_calls)), nan_from_(nan_from), calls_(calls) {
    set_num_residuals(3);
    mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(const double* const* p, double* r, double** jacobians) const override {
    const int call = ++*calls_;
    const bool bad = nan_calls_.count(call) || (nan_from_ > 0 && call >= nan_from_);
    for (int i = 0; i < 3; ++i) r[i] = bad ? std::nan("") : p[0][i] - (i + 1.0);
    if (jacobians && jacobians[0]) {
      std::fill(jacobians[0], jacobians[0] + 9, 0.0);
      for (int i = 0; i < 3; ++i) jacobians[0][i * 4] = 1.0;
    }
    return true;
  }

 private:
  std::set<int> nan_calls_;
  int nan_from_;
  int* calls_;
};

struct Fit {
  ParameterStore store;
  Adam adam;
  int calls = 0;
  std::unique_ptr<StochasticDriver> driver;
  Fit(std::set<int> nan_calls, int nan_from) : adam(store, Settings()) {
    store.AddFilled("x", 1, 3, 0.0);
    driver = std::make_unique<StochasticDriver>(
        store, adam, [this, nan_calls, nan_from](ceres::Problem&, StochasticDriver& d) {
          d.AddResidualBlock(0, new FlakyPull(nan_calls, nan_from, &calls), nullptr, {"x"});
        });
  }
  static AdamSettings Settings() {
    AdamSettings s;
    s.lr = ExponentialSchedule::Constant(0.05);
    return s;
  }
  TrainingLoopOptions Options(int iterations) {
    TrainingLoopOptions o;
    o.iterations = iterations;
    o.show_progress = false;
    o.stage = "test stage";
    o.guard.snapshot_every = 20;
    return o;
  }
};

TEST(DivergenceGuard, RollsBackANonFiniteStepLowersTheRateAndTrainsOn) {
  Fit fit({55}, 0);
  ::testing::internal::CaptureStdout();
  const TrainingResult r = Train(*fit.driver, 0, fit.Options(400));
  const std::string log = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(log.find("test stage: non-finite step at iteration 55"), std::string::npos) << log;
  EXPECT_NE(log.find("rolled back to iteration 41"), std::string::npos) << log;
  EXPECT_DOUBLE_EQ(fit.adam.learning_rate_scale(), 0.5);
  EXPECT_EQ(r.iterations, 400);
  EXPECT_TRUE(std::isfinite(r.last_loss));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(fit.store.Get("x").data[i], i + 1.0, 1e-2);
  // The rolled-back steps were taken again: 400 good steps plus the failed one and the 14 redone.
  EXPECT_EQ(fit.calls, 400 + 1 + 14);
  EXPECT_EQ(fit.adam.iteration(), 400);
}

TEST(DivergenceGuard, RestoresTheSnapshotExactly) {
  // After a rollback the values, the moments and Adam's counters are those of the snapshot.
  ParameterStore store;
  Adam adam(store, Fit::Settings());
  store.Add("x", 1, 2, {1.0, 2.0});
  adam.Step({std::vector<double>{0.3, -0.1}.data()});
  DivergenceGuard guard(store, adam, {"s", 10, 3, 0.5});
  guard.BeforeStep(1);
  const std::vector<double> before(store.Get("x").data, store.Get("x").data + 2);
  const std::vector<double> m(adam.FirstMoment(0), adam.FirstMoment(0) + 2);
  adam.Step({std::vector<double>{1.0, 1.0}.data()});
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(guard.Recover(2, "cost not finite"), 1);
  ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(std::vector<double>(store.Get("x").data, store.Get("x").data + 2), before);
  EXPECT_EQ(std::vector<double>(adam.FirstMoment(0), adam.FirstMoment(0) + 2), m);
  EXPECT_EQ(adam.iteration(), 1);
  EXPECT_EQ(adam.StepCount(0), 1);
}

TEST(DivergenceGuard, StopsWithAClearMessageAfterRepeatedFailure) {
  Fit fit({}, 30);  // every evaluation from the 30th on is NaN
  ::testing::internal::CaptureStdout();
  testing::ExpectError([&] { Train(*fit.driver, 0, fit.Options(200)); }, "test stage", "diverged",
                       "lower the learning rates");
  const std::string log = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(log.find("rolled back to iteration 21"), std::string::npos) << log;
  EXPECT_NEAR(fit.adam.learning_rate_scale(), std::pow(0.5, 5), 1e-15);
}

TEST(DivergenceGuard, CanBeSwitchedOff) {
  Fit fit({10}, 0);
  TrainingLoopOptions o = fit.Options(50);
  o.divergence_guard = false;
  testing::ExpectError([&] { Train(*fit.driver, 0, o); }, "cost not finite");
}

}  // namespace
}  // namespace sg
