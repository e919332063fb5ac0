// ceres::GradientChecker with an absolute floor: an entry fails when it differs from the numeric
// derivative by more than `relative` of the larger of the two AND by more than `floor`. Entries
// near zero (a ReLU unit that no input reaches, a weight seen only through saturated paths) sit at
// the finite differences' rounding level, where a relative test alone says nothing.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace sg::testing {

// One residual (a scalar loss) over blocks of the given sizes, made of a function: `evaluate` fills
// the residual and, for every non-null jacobians[b], dL/d(block b). For probing an analytic
// backward that is not a ceres::CostFunction of its own.
class FunctionCost : public ceres::CostFunction {
 public:
  using Evaluator = std::function<bool(const double* const*, double*, double**)>;
  FunctionCost(const std::vector<int>& block_sizes, Evaluator evaluate)
      : evaluate_(std::move(evaluate)) {
    set_num_residuals(1);
    for (int s : block_sizes) mutable_parameter_block_sizes()->push_back(s);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    return evaluate_(parameters, residuals, jacobians);
  }

 private:
  Evaluator evaluate_;
};

inline void ExpectGradientCheckerAgrees(const ceres::CostFunction& cost,
                                        const std::vector<const double*>& blocks,
                                        const ceres::NumericDiffOptions& numeric, double relative,
                                        double floor) {
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&cost, no_manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(blocks.data(), relative, &results);
  ASSERT_TRUE(results.return_value) << "the cost failed to evaluate";
  int bad = 0, checked = 0;
  for (size_t b = 0; b < results.jacobians.size(); ++b) {
    const auto& a = results.jacobians[b];
    const auto& n = results.numeric_jacobians[b];
    for (int r = 0; r < a.rows(); ++r)
      for (int c = 0; c < a.cols(); ++c) {
        ++checked;
        const double error = std::abs(a(r, c) - n(r, c));
        if (error > floor && error > relative * std::max(std::abs(a(r, c)), std::abs(n(r, c)))) {
          if (++bad <= 10)
            ADD_FAILURE() << "block " << b << " entry " << c << ": analytic " << a(r, c)
                          << ", numeric " << n(r, c);
        }
      }
  }
  EXPECT_EQ(bad, 0) << "of " << checked << " Jacobian entries";
  EXPECT_GT(checked, 0);
}

// The failures ExpectGradientCheckerAgrees reports, captured instead of failing the test: a
// negative control passes a deliberately wrong derivative and expects some.
inline std::vector<std::string> GradientCheckFailures(const ceres::CostFunction& cost,
                                                      const std::vector<const double*>& blocks,
                                                      const ceres::NumericDiffOptions& numeric,
                                                      double relative, double floor) {
  ::testing::TestPartResultArray results;
  {
    const ::testing::ScopedFakeTestPartResultReporter reporter(
        ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
    ExpectGradientCheckerAgrees(cost, blocks, numeric, relative, floor);
  }
  std::vector<std::string> messages;
  for (int i = 0; i < results.size(); ++i)
    messages.push_back(results.GetTestPartResult(i).message());
  return messages;
}

}  // namespace sg::testing
