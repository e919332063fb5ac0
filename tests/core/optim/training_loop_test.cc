#include "core/optim/training_loop.h"

#include <ceres/cost_function.h>
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "tests/expect_error.h"

namespace sg {
namespace {

// r = x - target per view, so view v's cost is 1/2 (x - v)^2.
class Pull final : public ceres::CostFunction {
 public:
  explicit Pull(double target) : target_(target) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(1);
  }
  bool Evaluate(const double* const* p, double* r, double** jacobians) const override {
    r[0] = p[0][0] - target_;
    if (jacobians && jacobians[0]) jacobians[0][0] = 1.0;
    return true;
  }

 private:
  double target_;
};

struct Fit {
  ParameterStore store;
  Adam adam;
  std::unique_ptr<StochasticDriver> driver;
  Fit() : adam(store, Rate()) {
    store.AddFilled("x", 1, 1, 0.0);
    driver =
        std::make_unique<StochasticDriver>(store, adam, [](ceres::Problem&, StochasticDriver& d) {
          for (int v = 0; v < 3; ++v) d.AddResidualBlock(v, new Pull(v), nullptr, {"x"});
        });
  }
  static AdamSettings Rate() {
    AdamSettings s;
    s.lr = ExponentialSchedule::Constant(0.01);
    return s;
  }
};

TrainingLoopOptions Quiet(int64_t iterations) {
  TrainingLoopOptions o;
  o.iterations = iterations;
  o.show_progress = false;
  return o;
}

TEST(TrainingLoop, SmoothsTheLossAndTrackedValuesAs3dgsFromTheFirstValue) {
  Fit fit;
  std::vector<double> losses, values;
  TrainingHooks hooks;
  hooks.tracked = {{"twice", true}};
  hooks.values = [&](int) {
    values.push_back(2.0 * losses.size());
    return std::vector<double>{values.back()};
  };
  hooks.before_step = [&](int64_t) {};
  hooks.after_step = [&](int64_t, int) { losses.push_back(0); };
  const TrainingResult r = Train(*fit.driver, 3, Quiet(5), hooks);
  EXPECT_EQ(r.iterations, 5);
  double ema = values[0];
  for (size_t i = 1; i < values.size(); ++i) ema = 0.4 * values[i] + 0.6 * ema;
  ASSERT_EQ(r.ema_values.size(), 1u);
  EXPECT_DOUBLE_EQ(r.ema_values[0], ema);
  EXPECT_FALSE(r.stopped_early);
}

TEST(TrainingLoop, ChecksEveryKIterationsAtStopAfterAndAtTheEnd) {
  Fit fit;
  std::vector<std::pair<int64_t, bool>> taken;
  TrainingHooks hooks;
  hooks.checkpoint = [&](int64_t it, bool final) { taken.emplace_back(it, final); };
  TrainingLoopOptions o = Quiet(10);
  o.checkpoint_every = 4;
  Train(*fit.driver, 1, o, hooks);
  EXPECT_EQ(taken, (std::vector<std::pair<int64_t, bool>>{{4, false}, {8, false}, {10, true}}));

  taken.clear();
  o.stop_after = 6;
  const TrainingResult r = Train(*fit.driver, 1, o, hooks);
  EXPECT_TRUE(r.stopped_early);
  EXPECT_EQ(r.iterations, 6);
  EXPECT_EQ(taken, (std::vector<std::pair<int64_t, bool>>{{4, false}, {6, false}}));
}

TEST(TrainingLoop, AResumedRunContinuesTheSameSequenceAndAFinishedOneTakesOnlyTheFinalCheckpoint) {
  Fit whole, split;
  ViewSampler a(9), b(9);
  Train(*whole.driver, a, Quiet(20));
  TrainingLoopOptions first = Quiet(20);
  first.stop_after = 7;
  Train(*split.driver, b, first);
  TrainingLoopOptions rest = Quiet(20);
  rest.first_iteration = 8;
  Train(*split.driver, b, rest);
  EXPECT_EQ(whole.store.Get("x").data[0], split.store.Get("x").data[0]);
  EXPECT_EQ(a.State(), b.State());

  std::vector<std::pair<int64_t, bool>> taken;
  TrainingHooks hooks;
  hooks.checkpoint = [&](int64_t it, bool final) { taken.emplace_back(it, final); };
  hooks.after_step = [](int64_t, int) { ADD_FAILURE() << "no step should run"; };
  TrainingLoopOptions done = Quiet(20);
  done.first_iteration = 21;
  EXPECT_EQ(Train(*split.driver, b, done, hooks).iterations, 20);
  EXPECT_EQ(taken, (std::vector<std::pair<int64_t, bool>>{{20, true}}));
}

TEST(TrainingLoop, TheProgressLineLabelsLossTermsUnweighted) {
  Fit fit;
  TrainingHooks hooks;
  hooks.tracked = {{"photometric", true}, {"PSNR", false, 2}};
  hooks.values = [](int) { return std::vector<double>{0.125, 31.5}; };
  TrainingLoopOptions o = Quiet(10);
  o.stage = "unit";
  o.show_progress = true;
  ::testing::internal::CaptureStderr();
  Train(*fit.driver, 1, o, hooks);
  const std::string out = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(out.find("(unweighted: photometric 0.1250) PSNR 31.50"), std::string::npos) << out;
}

TEST(TrainingLoop, Errors) {
  Fit fit;
  TrainingLoopOptions o = Quiet(5);
  o.first_iteration = 0;
  testing::ExpectError([&] { Train(*fit.driver, 1, o); }, "first iteration");
  TrainingHooks hooks;
  hooks.tracked = {{"a", true}};
  testing::ExpectError([&] { Train(*fit.driver, 1, Quiet(5), hooks); }, "tracked values");
  hooks.values = [](int) { return std::vector<double>{1.0, 2.0}; };
  testing::ExpectError([&] { Train(*fit.driver, 1, Quiet(5), hooks); }, "gave 2 values");
}

}  // namespace
}  // namespace sg
