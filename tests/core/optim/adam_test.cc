#include "core/optim/adam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/expect_error.h"

namespace sg {
namespace {

using testing::ExpectError;

AdamSettings Rate(double lr) {
  AdamSettings s;
  s.lr = ExponentialSchedule::Constant(lr);
  return s;
}

TEST(Schedule, EndpointsAndLogLinearMidpoint) {
  const ExponentialSchedule s{1e-2, 1e-4, 0, 1.0, 100};
  EXPECT_DOUBLE_EQ(s.At(0), 1e-2);
  EXPECT_DOUBLE_EQ(s.At(100), 1e-4);
  EXPECT_NEAR(s.At(50), 1e-3, 1e-17);  // log-linear: the geometric mean
  EXPECT_NEAR(s.At(25), std::sqrt(1e-2 * 1e-3), 1e-17);
  EXPECT_DOUBLE_EQ(s.At(1000), 1e-4);  // held after max_steps
  EXPECT_EQ(s.At(-1), 0.0);            // as 3DGS get_expon_lr_func
}

TEST(Schedule, DelayRisesAlongASineToOne) {
  const ExponentialSchedule s{1e-2, 1e-4, 10, 0.1, 100};
  const ExponentialSchedule plain{1e-2, 1e-4, 0, 1.0, 100};
  EXPECT_DOUBLE_EQ(s.At(0), 0.1 * 1e-2);
  EXPECT_DOUBLE_EQ(s.At(5), (0.1 + 0.9 * std::sin(0.25 * M_PI)) * plain.At(5));
  EXPECT_DOUBLE_EQ(s.At(10), plain.At(10));
  EXPECT_DOUBLE_EQ(s.At(60), plain.At(60));
}

TEST(Schedule, ConstantAndValidation) {
  const ExponentialSchedule c = ExponentialSchedule::Constant(0.05);
  EXPECT_EQ(c.At(0), 0.05);
  EXPECT_EQ(c.At(12345), 0.05);
  EXPECT_EQ((ExponentialSchedule{0.0, 0.0, 0, 1.0, 100}).At(3), 0.0);
  ExpectError(
      [] {
        ExponentialSchedule{1e-2, 0.0, 0, 1.0, 100}.Validate("lr of 'x'");
      },
      "lr of 'x'", "both rates > 0");
  ExpectError([] { ExponentialSchedule{-1.0, -1.0, 0, 1.0, 0}.Validate("s"); }, ">= 0");
}

TEST(Adam, OneStepMatchesHandComputedNumbers) {
  ParameterStore store;
  const int x = store.Add("x", 1, 2, {1.0, -2.0});
  Adam adam(store, Rate(0.1));
  const double g1[] = {0.5, -1.0};
  adam.Step({g1});
  // t = 1: m = 0.1 g, v = 0.001 g^2, m_hat = g, v_hat = g^2; x -= 0.1 g / (|g| + 1e-8).
  EXPECT_NEAR(store.Get(x).data[0], 0.900000002, 1e-15);
  EXPECT_NEAR(store.Get(x).data[1], -1.900000001, 1e-15);
  EXPECT_DOUBLE_EQ(adam.FirstMoment(x)[0], 0.05);
  EXPECT_DOUBLE_EQ(adam.FirstMoment(x)[1], -0.1);
  EXPECT_DOUBLE_EQ(adam.SecondMoment(x)[0], 0.00025);
  EXPECT_DOUBLE_EQ(adam.SecondMoment(x)[1], 0.001);
  EXPECT_EQ(adam.StepCount(x), 1);
  EXPECT_EQ(adam.iteration(), 1);
}

TEST(Adam, SecondStepAppliesBiasCorrections) {
  ParameterStore store;
  const int x = store.Add("x", 1, 2, {1.0, -2.0});
  Adam adam(store, Rate(0.1));
  const double g1[] = {0.5, -1.0}, g2[] = {0.1, 0.1};
  adam.Step({g1});
  adam.Step({g2});
  // m0 = 0.9 * 0.05 + 0.1 * 0.1 = 0.055, v0 = 0.999 * 0.00025 + 0.001 * 0.01 = 0.00025975,
  // m_hat = 0.055 / 0.19, v_hat = 0.00025975 / 0.001999: x0 = 0.900000002 - 0.0803040956...
  EXPECT_DOUBLE_EQ(adam.FirstMoment(x)[0], 0.055);
  EXPECT_NEAR(adam.SecondMoment(x)[0], 0.00025975, 1e-18);
  EXPECT_NEAR(store.Get(x).data[0], 0.8196959063846517, 1e-12);
  EXPECT_NEAR(store.Get(x).data[1], -1.8407351504087726, 1e-12);
}

TEST(Adam, TensorsWithoutGradientAreUntouchedAndCountTheirOwnSteps) {
  ParameterStore store;
  const int a = store.AddFilled("a", 1, 1, 0.0);
  const int b = store.AddFilled("b", 1, 1, 0.0);
  Adam adam(store, Rate(0.01));
  const double g[] = {2.0};
  adam.Step({g, nullptr});
  EXPECT_EQ(store.Get(b).data[0], 0.0);
  EXPECT_EQ(adam.StepCount(b), 0);
  adam.Step({nullptr, g});
  // b's first step has t = 1, so its update is lr * g / (|g| + eps) whatever the iteration.
  EXPECT_NEAR(store.Get(b).data[0], -0.01 * 2.0 / (2.0 + 1e-8), 1e-17);
  EXPECT_EQ(adam.StepCount(a), 1);
  EXPECT_EQ(adam.StepCount(b), 1);
  EXPECT_EQ(adam.iteration(), 2);
}

TEST(Adam, PerTensorEpsAndScheduleFollowTheIteration) {
  ParameterStore store;
  const int a = store.AddFilled("a", 1, 1, 0.0);
  const int b = store.AddFilled("b", 1, 1, 0.0);
  Adam adam(store, Rate(1.0));
  AdamSettings gaussian = Rate(1.0);
  gaussian.eps = 1e-15;  // 3DGS's eps for its Gaussians
  adam.Configure("b", gaussian);
  const double tiny[] = {1e-9};
  adam.Step({tiny, tiny});
  EXPECT_NEAR(store.Get(a).data[0], -1e-9 / (1e-9 + 1e-8), 1e-15);  // eps dominates
  EXPECT_NEAR(store.Get(b).data[0], -1.0, 1e-5);

  AdamSettings decaying;
  decaying.lr = {1e-2, 1e-4, 0, 1.0, 10};
  adam.Configure("a", decaying);
  adam.set_iteration(4);
  EXPECT_DOUBLE_EQ(adam.NextLearningRate(a), decaying.lr.At(5));  // 1-based step numbers
  EXPECT_DOUBLE_EQ(adam.NextLearningRate(a), 1e-3);
}

TEST(Adam, MomentsFollowKeepRowsAndAppendRows) {
  ParameterStore store;
  const int x = store.AddFilled("x", 3, 1, 0.0);
  Adam adam(store, Rate(0.1));
  const double g1[] = {1.0, 2.0, 3.0};
  adam.Step({g1});
  const double x2 = store.Get(x).data[2], x0 = store.Get(x).data[0];
  store.KeepRows("x", {2, 0});
  const double appended = 5.0;
  store.AppendRows("x", &appended, 1);
  ASSERT_EQ(store.Get(x).rows, 3);
  EXPECT_NEAR(adam.FirstMoment(x)[0], 0.3, 1e-16);
  EXPECT_NEAR(adam.FirstMoment(x)[1], 0.1, 1e-16);
  EXPECT_EQ(adam.FirstMoment(x)[2], 0.0);
  EXPECT_EQ(adam.SecondMoment(x)[2], 0.0);

  const double g2[] = {1.0, 1.0, 1.0};
  adam.Step({g2});
  // Step 2 (t = 2) from the carried moments (rows 0, 1) and from zero moments (row 2).
  const double bc1 = 1.0 - 0.9 * 0.9, bc2 = 1.0 - 0.999 * 0.999;
  const auto expected = [&](double x_old, double m_old, double v_old) {
    const double m = 0.9 * m_old + 0.1, v = 0.999 * v_old + 0.001;
    return x_old - 0.1 * (m / bc1) / (std::sqrt(v / bc2) + 1e-8);
  };
  EXPECT_NEAR(store.Get(x).data[0], expected(x2, 0.3, 0.009), 1e-12);
  EXPECT_NEAR(store.Get(x).data[1], expected(x0, 0.1, 0.001), 1e-12);
  EXPECT_NEAR(store.Get(x).data[2], expected(5.0, 0.0, 0.0), 1e-12);
  EXPECT_NEAR(adam.FirstMoment(x)[2], 0.1, 1e-16);
}

TEST(Adam, RefusesNonFiniteGradientsNamingTheTensorAndChangesNothing) {
  ParameterStore store;
  store.AddFilled("means", 1, 2, 1.0);
  store.AddFilled("scales", 2, 2, 1.0);
  Adam adam(store, Rate(0.1));
  const double good[] = {1.0, 1.0};
  const double bad[] = {0.0, 0.0, std::numeric_limits<double>::quiet_NaN(), 0.0};
  ExpectError([&] { adam.Step({good, bad}); }, "'scales'", "not finite", "row 1, column 0");
  const double inf[] = {0.0, std::numeric_limits<double>::infinity(), 0.0, 0.0};
  ExpectError([&] { adam.Step({good, inf}); }, "'scales'", "row 0, column 1");
  EXPECT_EQ(store.Get("means").data[0], 1.0);
  EXPECT_EQ(adam.iteration(), 0);
  EXPECT_EQ(adam.StepCount(0), 0);
  ExpectError([&] { adam.Step({good}); }, "1 gradients for 2 tensors");
}

TEST(Adam, ValidatesSettings) {
  ParameterStore store;
  Adam adam(store);
  AdamSettings s;
  s.beta1 = 1.0;
  ExpectError([&] { adam.Configure("anchor_feat", s); }, "'anchor_feat'", "betas");
  s = AdamSettings();
  s.eps = 0.0;
  ExpectError([&] { adam.Configure("anchor_feat", s); }, "eps");
}

}  // namespace
}  // namespace sg
