#include "core/model/language_field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/expect_error.h"
#include "tests/gradient_check.h"

namespace sg {
namespace {

using testing::ExpectError;
using testing::FunctionCost;

TEST(NormalisedPositions, MapsTheBoundingBoxByItsLargestSide) {
  // Box (0,0,0)-(4,2,1): centre (2, 1, 0.5), half of the largest side 2.
  RowMatrix<float> c(3, 3);
  c << 0, 0, 0,  //
      4, 2, 0,   //
      2, 1, 1;
  const RowMatrix<float> p = NormalisedPositions(c);
  RowMatrix<float> expected(3, 3);
  expected << -1, -0.5f, -0.25f,  //
      1, 0.5f, -0.25f,            //
      0, 0, 0.25f;
  EXPECT_EQ(p, expected);
  // One SuperG: no extent, the centre maps to the origin (the 1e-6 guard keeps it finite).
  RowMatrix<float> one(1, 3);
  one << 5, -3, 2;
  EXPECT_EQ(NormalisedPositions(one), RowMatrix<float>::Zero(1, 3));
  EXPECT_EQ(NormalisedPositions(RowMatrix<float>(0, 3)).rows(), 0);
}

TEST(LanguageField, AddsTheLatentDecoderAndPositions) {
  RowMatrix<float> centres(60, 3);
  std::mt19937 gen(1);
  std::uniform_real_distribution<float> u(-3, 3);
  for (Eigen::Index k = 0; k < centres.size(); ++k) centres.data()[k] = u(gen);
  ParameterStore store;
  std::mt19937_64 rng(2);
  LanguageField::AddTensors(centres, {8, 6, 5}, rng, &store);
  EXPECT_EQ(
      LanguageField::TensorNames(),
      (std::vector<std::string>{"language.latent", "language.decoder.w1", "language.decoder.b1",
                                "language.decoder.w2", "language.decoder.b2"}));
  const LanguageFieldShape shape = LanguageField::ReadShape(store);
  EXPECT_EQ(shape.latent, 8);
  EXPECT_EQ(shape.hidden, 6);
  EXPECT_EQ(shape.out, 5);
  EXPECT_EQ(store.Get(LanguageField::kDecoder + std::string(".w1")).rows, 8 + 3);
  // Latents ~ N(0, 0.1): 480 draws give a sample deviation within 10% of it.
  const TensorView latent = store.Get(LanguageField::kLatent);
  double sum2 = 0;
  for (int64_t k = 0; k < latent.size(); ++k) sum2 += latent.data[k] * latent.data[k];
  EXPECT_NEAR(std::sqrt(sum2 / latent.size()), 0.1, 0.01);
  const RowMatrix<float> p = NormalisedPositions(centres);
  const TensorView position = store.Get(LanguageField::kPosition);
  for (int j = 0; j < 60; ++j)
    for (int a = 0; a < 3; ++a) ASSERT_EQ(position.at(j, a), double(p(j, a)));

  ExpectError([&] { LanguageField::AddTensors(RowMatrix<float>(2, 2), {}, rng, &store); },
              "stage 3", "S x 3");
  ParameterStore bad;
  bad.Add(LanguageField::kLatent, 4, 7);  // the decoder expects 8 + 3 inputs
  bad.Add(LanguageField::kPosition, 4, 3);
  AddMlp(&bad, LanguageField::kDecoder, {11, 6, 5}, rng);
  ExpectError([&] { LanguageField::ReadShape(bad); }, "language.decoder",
              "does not match the latent and position");
}

struct RandomField {
  LanguageFieldShape shape{4, 6, 5};
  int S = 7;
  ParameterStore store;
  RowMatrix<double> r;  // dL/d features of L = sum r ∘ features

  explicit RandomField(unsigned seed) {
    std::mt19937_64 rng(seed);
    RowMatrix<float> centres(S, 3);
    std::normal_distribution<double> n(0, 1);
    for (Eigen::Index k = 0; k < centres.size(); ++k) centres.data()[k] = float(n(rng));
    LanguageField::AddTensors(centres, shape, rng, &store);
    // Latents of order 1, so that F_L's input is not dominated by the positions.
    const TensorView latent = store.Get(LanguageField::kLatent);
    for (int64_t k = 0; k < latent.size(); ++k) latent.data[k] *= 10;
    r.resize(S, shape.out);
    for (Eigen::Index k = 0; k < r.size(); ++k) r.data()[k] = n(rng);
  }
  std::vector<const double*> Blocks() const {
    std::vector<const double*> b;
    for (const std::string& name : LanguageField::TensorNames()) b.push_back(store.Get(name).data);
    return b;
  }
  std::vector<int> BlockSizes() const {
    std::vector<int> sizes;
    for (const std::string& name : LanguageField::TensorNames())
      sizes.push_back(static_cast<int>(store.Get(name).size()));
    return sizes;
  }
  // With `unprojected`, dL/d raw is taken as dL/d features / |raw|, leaving out the radial part
  // the normalisation removes: a plausible wrong derivative, the negative control.
  FunctionCost Cost(bool unprojected = false) const {
    const double* position = store.Get(LanguageField::kPosition).data;
    return FunctionCost(
        BlockSizes(), [this, position, unprojected](const double* const* p, double* residual,
                                                    double** jacobians) {
          LanguageDecoding<double> d;
          DecodeLanguage<double>(shape, S, p[0], p + 1, position, &d);
          residual[0] = (d.features.array() * r.array()).sum();
          if (!jacobians) return true;
          RowMatrix<double> d_latent;
          MlpGradients<double> g;
          if (unprojected) {
            RowMatrix<double> d_input;
            MlpBackward(d.weights, d.input, d.hidden,
                        RowMatrix<double>(d.norm.cwiseInverse().asDiagonal() * r), &g, &d_input);
            d_latent = d_input.leftCols(shape.latent);
          } else {
            DecodeLanguageBackward(d, r, &d_latent, &g);
          }
          const double* sources[5] = {d_latent.data(), g.w1.data(), g.b1.data(), g.w2.data(),
                                      g.b2.data()};
          const std::vector<int> sizes = BlockSizes();
          for (int b = 0; b < 5; ++b)
            if (jacobians[b]) std::copy(sources[b], sources[b] + sizes[b], jacobians[b]);
          return true;
        });
  }
};

ceres::NumericDiffOptions SmallSteps() {
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;  // not across the ReLU kinks
  return numeric;
}

TEST(DecodeLanguage, FeaturesAreTheNormalisedDecoderOutput) {
  const RandomField f(1);
  const std::vector<const double*> b = f.Blocks();
  const double* position = f.store.Get(LanguageField::kPosition).data;
  LanguageDecoding<double> d;
  DecodeLanguage<double>(f.shape, f.S, b[0], b.data() + 1, position, &d);
  const MlpWeights<double> m({f.shape.latent + 3, f.shape.hidden, f.shape.out}, b.data() + 1);
  for (int j = 0; j < f.S; ++j) {
    RowMatrix<double> x(1, f.shape.latent + 3), y, hidden;
    for (int k = 0; k < f.shape.latent; ++k) x(0, k) = b[0][j * f.shape.latent + k];
    for (int a = 0; a < 3; ++a) x(0, f.shape.latent + a) = position[3 * j + a];
    m.Forward(x, &y, &hidden);
    EXPECT_NEAR(d.norm[j], y.norm(), 1e-12);
    for (int c = 0; c < f.shape.out; ++c) EXPECT_NEAR(d.features(j, c), y(0, c) / y.norm(), 1e-12);
  }
  // The float path gives the same unit features.
  LanguageDecoding<float> df;
  DecodeLanguage<float>(f.shape, f.S, b[0], b.data() + 1, position, &df);
  EXPECT_LT((df.features.cast<double>() - d.features).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(DecodeLanguage, BackwardAgreesWithFiniteDifferences) {
  for (unsigned seed : {1u, 2u}) {
    const RandomField f(seed);
    const FunctionCost cost = f.Cost();
    testing::ExpectGradientCheckerAgrees(cost, f.Blocks(), SmallSteps(), 1e-6, 1e-9);
  }
}

TEST(DecodeLanguage, GradientCheckCatchesTheUnprojectedDerivative) {
  const RandomField f(1);
  const FunctionCost cost = f.Cost(/*unprojected=*/true);
  const std::vector<std::string> failures =
      testing::GradientCheckFailures(cost, f.Blocks(), SmallSteps(), 1e-6, 1e-9);
  EXPECT_GT(failures.size(), 5u);
}

}  // namespace
}  // namespace sg
