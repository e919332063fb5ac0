#include "losses/costs/scalar_objective_cost.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <ceres/numeric_diff_options.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "tests/expect_error.h"

namespace sg {
namespace {

constexpr double kTargetA[3] = {0.3, -1.2, 2.0};
constexpr double kTargetB[2] = {0.7, -0.4};
constexpr double kWeightA[3] = {1.0, 0.5, 2.0};

// log(cosh(z)) without overflow.
double LogCosh(double z) {
  const double a = std::abs(z);
  return a + std::log1p(std::exp(-2.0 * a)) - std::log(2.0);
}

// L = offset + sum_i w_i (a_i - t_i)^2 + sum_j logcosh(b_j - s_j) + (a_0 - t_0 + b_1 - s_1)^2 / 2:
// two blocks, coupled, minimum `offset` at a = t, b = s. `bug` scales one gradient entry.
class ToyObjective : public ScalarObjectiveCost {
 public:
  explicit ToyObjective(double offset = 0.0, double bug = 1.0)
      : ScalarObjectiveCost({3, 2}), offset_(offset), bug_(bug) {}

  static double Value(const double* a, const double* b, double offset) {
    const double c = a[0] - kTargetA[0] + b[1] - kTargetB[1];
    double l = offset + 0.5 * c * c;
    for (int i = 0; i < 3; ++i) l += kWeightA[i] * (a[i] - kTargetA[i]) * (a[i] - kTargetA[i]);
    for (int j = 0; j < 2; ++j) l += LogCosh(b[j] - kTargetB[j]);
    return l;
  }
  static void Gradient(const double* a, const double* b, double* ga, double* gb) {
    const double c = a[0] - kTargetA[0] + b[1] - kTargetB[1];
    for (int i = 0; i < 3; ++i) ga[i] = 2.0 * kWeightA[i] * (a[i] - kTargetA[i]);
    for (int j = 0; j < 2; ++j) gb[j] = std::tanh(b[j] - kTargetB[j]);
    ga[0] += c;
    gb[1] += c;
  }

 protected:
  bool EvaluateObjective(double const* const* parameters, double* objective,
                         double** gradients) const override {
    *objective = Value(parameters[0], parameters[1], offset_);
    if (gradients != nullptr) {
      double ga[3], gb[2];
      Gradient(parameters[0], parameters[1], ga, gb);
      gb[1] *= bug_;
      if (gradients[0] != nullptr) std::copy(ga, ga + 3, gradients[0]);
      if (gradients[1] != nullptr) std::copy(gb, gb + 2, gradients[1]);
    }
    return true;
  }

 private:
  double offset_, bug_;
};

// Returns a fixed objective value (NaN, negative, ...) with a zero gradient.
class ConstantObjective : public ScalarObjectiveCost {
 public:
  explicit ConstantObjective(double value) : ScalarObjectiveCost({2}), value_(value) {}

 protected:
  bool EvaluateObjective(double const* const*, double* objective,
                         double** gradients) const override {
    *objective = value_;
    if (gradients != nullptr && gradients[0] != nullptr) gradients[0][0] = gradients[0][1] = 0.0;
    return true;
  }

 private:
  double value_;
};

const std::vector<const ceres::Manifold*>* kEuclidean = nullptr;

TEST(ScalarObjectiveCost, PassesGradientChecker) {
  const ToyObjective cost(0.25);
  const ceres::GradientChecker checker(&cost, kEuclidean, ceres::NumericDiffOptions());
  double a[3] = {1.1, -0.3, 1.4}, b[2] = {-0.5, 0.9};
  const double* params[2] = {a, b};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(params, 1e-9, &results)) << results.error_log;
  EXPECT_LT(results.maximum_relative_error, 1e-9);
}

TEST(ScalarObjectiveCost, GradientCheckerCatchesWrongGradient) {
  const ToyObjective cost(0.25, /*bug=*/1.001);
  const ceres::GradientChecker checker(&cost, kEuclidean, ceres::NumericDiffOptions());
  double a[3] = {1.1, -0.3, 1.4}, b[2] = {-0.5, 0.9};
  const double* params[2] = {a, b};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_FALSE(checker.Probe(params, 1e-6, &results));
  EXPECT_GT(results.maximum_relative_error, 1e-4);
  EXPECT_NE(results.error_log.find("(1,0,1)"), std::string::npos) << results.error_log;
}

TEST(ScalarObjectiveCost, CostIsObjectiveAndGradientIsExact) {
  const ToyObjective cost;
  double a[3] = {0.2, 0.8, -1.0}, b[2] = {3.0, -2.5};
  const double* params[2] = {a, b};
  double r = 0.0, ja[3], jb[2];
  double* jacobians[2] = {ja, jb};
  ASSERT_TRUE(cost.Evaluate(params, &r, jacobians));
  const double l = ToyObjective::Value(a, b, 0.0);
  EXPECT_NEAR(0.5 * r * r, l + 0.5 * ScalarObjectiveCost::kEpsilon, 1e-15 * l);
  double ga[3], gb[2];
  ToyObjective::Gradient(a, b, ga, gb);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ja[i] * r, ga[i], 1e-15 * std::abs(ga[i])) << i;
  for (int j = 0; j < 2; ++j) EXPECT_NEAR(jb[j] * r, gb[j], 1e-15 * std::abs(gb[j])) << j;

  // Residual alone, and a constant block (null Jacobian) beside a free one.
  double r2 = 0.0, jb2[2] = {0.0, 0.0};
  ASSERT_TRUE(cost.Evaluate(params, &r2, nullptr));
  EXPECT_EQ(r2, r);
  double* partial[2] = {nullptr, jb2};
  ASSERT_TRUE(cost.Evaluate(params, &r2, partial));
  EXPECT_EQ(jb2[0], jb[0]);
  EXPECT_EQ(jb2[1], jb[1]);
}

TEST(ScalarObjectiveCost, LbfgsReachesKnownMinimum) {
  for (const double offset : {0.125, 0.0}) {
    double a[3] = {2.0, 1.0, -1.0}, b[2] = {-2.0, 3.0};
    ceres::Problem problem;
    problem.AddResidualBlock(new ToyObjective(offset), nullptr, a, b);
    ceres::Solver::Options options;
    options.minimizer_type = ceres::LINE_SEARCH;
    options.line_search_direction_type = ceres::LBFGS;
    options.max_num_iterations = 500;
    options.function_tolerance = 1e-15;
    options.gradient_tolerance = 1e-13;
    options.parameter_tolerance = 1e-15;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
    EXPECT_NEAR(summary.final_cost, offset + 0.5 * ScalarObjectiveCost::kEpsilon, 1e-11)
        << summary.FullReport();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[i], kTargetA[i], 1e-5) << "offset " << offset;
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(b[j], kTargetB[j], 1e-5) << "offset " << offset;
  }
}

TEST(ScalarObjectiveCost, PerfectFitHasFiniteResidualAndJacobian) {
  const ToyObjective cost;
  double a[3] = {kTargetA[0], kTargetA[1], kTargetA[2]}, b[2] = {kTargetB[0], kTargetB[1]};
  const double* params[2] = {a, b};
  double r = -1.0, ja[3], jb[2];
  double* jacobians[2] = {ja, jb};
  ASSERT_TRUE(cost.Evaluate(params, &r, jacobians));
  EXPECT_DOUBLE_EQ(r, std::sqrt(ScalarObjectiveCost::kEpsilon));
  for (double v : ja) EXPECT_EQ(v, 0.0);
  for (double v : jb) EXPECT_EQ(v, 0.0);
}

TEST(ScalarObjectiveCost, RejectsNanNegativeAndInfiniteObjectives) {
  double p[2] = {0.0, 0.0};
  const double* params[1] = {p};
  double r = 0.0, j[2];
  double* jacobians[1] = {j};
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), -1e-3, std::numeric_limits<double>::infinity()}) {
    const ConstantObjective cost(bad);
    EXPECT_FALSE(cost.Evaluate(params, &r, jacobians)) << bad;
    EXPECT_FALSE(cost.Evaluate(params, &r, nullptr)) << bad;
  }
  EXPECT_TRUE(ConstantObjective(0.0).Evaluate(params, &r, jacobians));
}

TEST(ScalarObjectiveCost, RejectsBadBlockSizesAndFailedObjectives) {
  struct Empty : ScalarObjectiveCost {
    explicit Empty(const std::vector<int32_t>& sizes) : ScalarObjectiveCost(sizes) {}
    bool EvaluateObjective(double const* const*, double*, double**) const override { return false; }
  };
  testing::ExpectError([] { Empty e({}); }, "ScalarObjectiveCost", "at least one");
  testing::ExpectError([] { Empty e({3, 0}); }, "ScalarObjectiveCost", "block 1", "size 0");
  // A failing objective fails the evaluation.
  const Empty failing({1});
  double p = 0.0, r = 0.0;
  const double* params[1] = {&p};
  EXPECT_FALSE(failing.Evaluate(params, &r, nullptr));
}

}  // namespace
}  // namespace sg
