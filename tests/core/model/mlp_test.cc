#include "core/model/mlp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/expect_error.h"
#include "tests/gradient_check.h"

namespace sg {
namespace {

using testing::FunctionCost;

TEST(Mlp, AddsFourTensorsWithTorchLinearInitialisation) {
  ParameterStore store;
  std::mt19937_64 rng(3);
  AddMlp(&store, "m", {16, 9, 4}, rng);
  EXPECT_EQ(store.Names(), (std::vector<std::string>{"m.w1", "m.b1", "m.w2", "m.b2"}));
  const MlpShape s = ReadMlpShape(store, "m");
  EXPECT_EQ(s.in, 16);
  EXPECT_EQ(s.hidden, 9);
  EXPECT_EQ(s.out, 4);
  // nn.Linear: uniform in +-1/sqrt(fan_in), the first layer's fan-in 16 (bound 0.25), the
  // second's 9 (bound 1/3). The weight matrices' largest draws (of 144 and 36
  // values) come close to their bounds.
  const double bounds[4] = {0.25, 0.25, 1.0 / 3.0, 1.0 / 3.0};
  for (int t = 0; t < 4; ++t) {
    const TensorView v = store.Get(t);
    double largest = 0;
    for (int64_t k = 0; k < v.size(); ++k) largest = std::max(largest, std::abs(v.data[k]));
    EXPECT_LE(largest, bounds[t]) << store.Name(t);
    if (v.size() >= 36) {
      EXPECT_GT(largest, 0.8 * bounds[t]) << store.Name(t);
    }
  }
}

TEST(Mlp, RejectsBadSizesAndInconsistentTensors) {
  ParameterStore store;
  std::mt19937_64 rng(0);
  testing::ExpectError(
      [&] {
        AddMlp(&store, "m", {3, 0, 2}, rng);
      },
      "m", "MLP sizes must be positive");
  store.Add("bad.w1", 3, 4);
  store.Add("bad.b1", 1, 4);
  store.Add("bad.w2", 5, 2);  // 5 rows for a hidden layer of 4
  store.Add("bad.b2", 1, 2);
  testing::ExpectError([&] { ReadMlpShape(store, "bad"); }, "bad",
                       "inconsistent MLP tensor shapes");
}

TEST(Mlp, ForwardMatchesAHandComputedValue) {
  // x = (1, 2); x W1 + b1 = (1 + 1 + 0, -1 + 2 - 4) = (2, -3), ReLU (2, 0);
  // y = 2 * 3 + 0 * 5 + 0.5 = 6.5, and 2 * -1 + 0 * 7 + 0 = -2.
  const std::vector<double> w1 = {1, -1, 0.5, 1}, b1 = {0, -4}, w2 = {3, -1, 5, 7}, b2 = {0.5, 0};
  const double* tensors[4] = {w1.data(), b1.data(), w2.data(), b2.data()};
  const MlpWeights<double> m({2, 2, 2}, tensors);
  RowMatrix<double> x(1, 2), y, hidden;
  x << 1, 2;
  m.Forward(x, &y, &hidden);
  EXPECT_DOUBLE_EQ(hidden(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(hidden(0, 1), 0.0);
  EXPECT_DOUBLE_EQ(y(0, 0), 6.5);
  EXPECT_DOUBLE_EQ(y(0, 1), -2.0);
  // dL/dy = (1, 0): dL/dW2 = hiddenᵀ dy, dL/db1 = (dy W2ᵀ) masked by the active unit = (3, 0),
  // dL/dW1 = xᵀ (3, 0), dL/dx = (3, 0) W1ᵀ = (3, 1.5).
  RowMatrix<double> dy(1, 2), dx;
  dy << 1, 0;
  MlpGradients<double> g;
  MlpBackward(m, x, hidden, dy, &g, &dx);
  EXPECT_DOUBLE_EQ(g.w2(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(g.w2(1, 0), 0.0);
  EXPECT_DOUBLE_EQ(g.b2[0], 1.0);
  EXPECT_DOUBLE_EQ(g.b1[0], 3.0);
  EXPECT_DOUBLE_EQ(g.b1[1], 0.0);
  EXPECT_DOUBLE_EQ(g.w1(1, 0), 6.0);
  EXPECT_DOUBLE_EQ(dx(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(dx(0, 1), 1.5);
}

// L = sum of R ∘ y over a batch of rows, as a cost over the four weight blocks and the input.
// `wrong` scales one entry of dL/dW1 (the negative control).
FunctionCost LinearLossOfOutputs(const MlpShape& s, const RowMatrix<double>& r, int rows,
                                 bool wrong = false) {
  return FunctionCost(
      {s.in * s.hidden, s.hidden, s.hidden * s.out, s.out, rows * s.in},
      [s, r, rows, wrong](const double* const* p, double* residual, double** jacobians) {
        const MlpWeights<double> m(s, p);
        const RowMatrix<double> x = Eigen::Map<const RowMatrix<double>>(p[4], rows, s.in);
        RowMatrix<double> y, hidden;
        m.Forward(x, &y, &hidden);
        residual[0] = (y.array() * r.array()).sum();
        if (!jacobians) return true;
        MlpGradients<double> g;
        RowMatrix<double> dx;
        MlpBackward(m, x, hidden, r, &g, &dx);
        if (wrong) g.w1(0, 0) *= 1.01;
        const double* data[5] = {g.w1.data(), g.b1.data(), g.w2.data(), g.b2.data(), dx.data()};
        const Eigen::Index sizes[5] = {g.w1.size(), g.b1.size(), g.w2.size(), g.b2.size(),
                                       dx.size()};
        for (int b = 0; b < 5; ++b)
          if (jacobians[b]) std::copy(data[b], data[b] + sizes[b], jacobians[b]);
        return true;
      });
}

struct RandomMlpProblem {
  MlpShape shape{3, 6, 2};
  int rows = 0;
  std::vector<std::vector<double>> blocks;  // w1, b1, w2, b2, x
  RowMatrix<double> r;

  RandomMlpProblem(int rows_, unsigned seed) : rows(rows_) {
    std::mt19937_64 rng(seed);
    ParameterStore store;
    AddMlp(&store, "m", shape, rng);
    for (int t = 0; t < 4; ++t) {
      const TensorView v = store.Get(t);
      blocks.emplace_back(v.data, v.data + v.size());
    }
    std::normal_distribution<double> n(0, 1);
    blocks.emplace_back(static_cast<size_t>(rows) * shape.in);
    for (double& v : blocks.back()) v = n(rng);
    r.resize(rows, shape.out);
    for (Eigen::Index k = 0; k < r.size(); ++k) r.data()[k] = n(rng);
  }
  std::vector<const double*> pointers() const {
    std::vector<const double*> p;
    for (const auto& b : blocks) p.push_back(b.data());
    return p;
  }
};

ceres::NumericDiffOptions SmallSteps() {
  // Small steps: Ridders' default first step (1e-2 of the parameter) crosses the ReLU kinks.
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;
  return numeric;
}

TEST(Mlp, BackwardAgreesWithFiniteDifferences) {
  const RandomMlpProblem p(7, 1);
  const FunctionCost cost = LinearLossOfOutputs(p.shape, p.r, p.rows);
  testing::ExpectGradientCheckerAgrees(cost, p.pointers(), SmallSteps(), 1e-6, 1e-9);
}

TEST(Mlp, GradientCheckCatchesAWrongDerivative) {
  const RandomMlpProblem p(7, 1);
  const FunctionCost cost = LinearLossOfOutputs(p.shape, p.r, p.rows, /*wrong=*/true);
  // Only the scaled entry of W1 disagrees.
  const std::vector<std::string> failures =
      testing::GradientCheckFailures(cost, p.pointers(), SmallSteps(), 1e-6, 1e-9);
  ASSERT_EQ(failures.size(), 2u);  // the entry, then the count of bad entries
  EXPECT_NE(failures[0].find("block 0 entry 0:"), std::string::npos) << failures[0];
}

TEST(Mlp, BatchesOverSeveralRowBlocksSumTheirGradients) {
  // 5000 rows run as three row blocks; the weight gradients must be the sum over all rows, as one
  // block computes them row by row.
  const RandomMlpProblem p(5000, 2);
  const std::vector<const double*> t = p.pointers();
  const MlpWeights<double> m(p.shape, t.data());
  const RowMatrix<double> x = Eigen::Map<const RowMatrix<double>>(t[4], p.rows, p.shape.in);
  RowMatrix<double> y, hidden, dx;
  m.Forward(x, &y, &hidden);
  MlpGradients<double> all;
  MlpBackward(m, x, hidden, p.r, &all, &dx);
  MlpGradients<double> sum;
  sum.w1 = RowMatrix<double>::Zero(p.shape.in, p.shape.hidden);
  sum.b1 = Eigen::RowVectorXd::Zero(p.shape.hidden);
  for (int row = 0; row < p.rows; ++row) {
    RowMatrix<double> yr, hr, dxr;
    const RowMatrix<double> xr = x.row(row);
    m.Forward(xr, &yr, &hr);
    ASSERT_NEAR((yr - y.row(row)).norm(), 0.0, 1e-12) << row;
    MlpGradients<double> g;
    MlpBackward(m, xr, hr, RowMatrix<double>(p.r.row(row)), &g, &dxr);
    sum.w1 += g.w1;
    sum.b1 += g.b1;
    ASSERT_NEAR((dxr - dx.row(row)).norm(), 0.0, 1e-12) << row;
  }
  EXPECT_NEAR((sum.w1 - all.w1).norm(), 0.0, 1e-9 * all.w1.norm());
  EXPECT_NEAR((sum.b1 - all.b1).norm(), 0.0, 1e-9 * all.b1.norm());
  EXPECT_GT(all.w1.norm(), 1.0);  // not trivially zero
}

TEST(Mlp, FloatWeightsAndTensorAsFloatFollowTheDoubles) {
  const RandomMlpProblem p(4, 3);
  const std::vector<const double*> t = p.pointers();
  const MlpWeights<double> md(p.shape, t.data());
  const MlpWeights<float> mf(p.shape, t.data());
  const RowMatrix<double> x = Eigen::Map<const RowMatrix<double>>(t[4], p.rows, p.shape.in);
  RowMatrix<double> yd, hd;
  RowMatrix<float> yf, hf;
  md.Forward(x, &yd, &hd);
  mf.Forward(x.cast<float>(), &yf, &hf);
  EXPECT_LT((yf.cast<double>() - yd).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(mf.shape().hidden, 6);
  std::vector<double> values = {1.5, -2.25, 3, 4, 5, 6};
  const RowMatrix<float> m = TensorAsFloat({values.data(), 2, 3});
  ASSERT_EQ(m.rows(), 2);
  EXPECT_FLOAT_EQ(m(0, 1), -2.25f);
  EXPECT_FLOAT_EQ(m(1, 0), 4.0f);  // row-major, as the store
}

}  // namespace
}  // namespace sg
