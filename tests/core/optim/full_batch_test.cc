#include "core/optim/full_batch.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/expect_error.h"

namespace sg {
namespace {

// Rosenbrock's function over two one-element blocks as one residual r = sqrt(2 L + eps) with
// Jacobian dL/dx / r: the scalar-objective form, written out by hand so the test needs no losses.
class Rosenbrock final : public ceres::CostFunction {
 public:
  Rosenbrock() {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(1);
    mutable_parameter_block_sizes()->push_back(1);
  }
  bool Evaluate(const double* const* p, double* r, double** jacobians) const override {
    const double x = p[0][0], y = p[1][0];
    const double L = (1 - x) * (1 - x) + 100 * (y - x * x) * (y - x * x);
    r[0] = std::sqrt(2 * L + 1e-12);
    if (jacobians) {
      if (jacobians[0]) jacobians[0][0] = (-2 * (1 - x) - 400 * x * (y - x * x)) / r[0];
      if (jacobians[1]) jacobians[1][0] = 200 * (y - x * x) / r[0];
    }
    return true;
  }
};

TEST(FullBatch, LbfgsFindsTheRosenbrockMinimumAndWritesItIntoTheStore) {
  ParameterStore store;
  store.Add("x", 1, 1, {-1.2});
  store.Add("y", 1, 1, {1.0});
  FullBatchOptions options;
  options.max_iterations = 200;
  options.show_progress = false;
  const FullBatchResult r = MinimizeFullBatch(Rosenbrock(), {"x", "y"}, &store, options);
  EXPECT_NEAR(store.Get("x").data[0], 1.0, 1e-4);
  EXPECT_NEAR(store.Get("y").data[0], 1.0, 1e-4);
  EXPECT_NEAR(r.initial_cost, 24.2, 1e-9);  // L(-1.2, 1) = 4.84 + 100 * 0.1936
  EXPECT_LT(r.final_cost, 1e-8);
  EXPECT_GT(r.iterations, 5);
  EXPECT_GE(r.evaluations, r.iterations);
}

TEST(FullBatch, RefusesCostsThatDoNotMatchTheTensors) {
  ParameterStore store;
  store.Add("x", 1, 2, {0.0, 0.0});
  store.Add("y", 1, 1, {0.0});
  FullBatchOptions options;
  options.stage = "unit";
  testing::ExpectError(
      [&] {
        MinimizeFullBatch(Rosenbrock(), {"x", "y"}, &store, options);
      },
      "unit", "tensor 'x'");
  testing::ExpectError([&] { MinimizeFullBatch(Rosenbrock(), {"y"}, &store, options); }, "unit",
                       "2 parameter blocks, given 1");
}

}  // namespace
}  // namespace sg
