#include "experiments/language/registration_language.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "core/model/language_field.h"
#include "experiments/language/average_language.h"
#include "tests/expect_error.h"
#include "tests/random_language_view.h"

namespace sg {
namespace {

LanguageProblem RandomProblem(int S, int views, int D) {
  LanguageProblem p;
  p.num_superg = S;
  p.feature_dim = D;
  p.centres = RowMatrix<float>::Zero(S, 3);
  for (int v = 0; v < views; ++v) p.views.push_back(RandomView(S, 60, 3, D, 10 + v));
  return p;
}

// The registration objective's minimiser from dense normal equations, rows normalised.
RowMatrix<double> DenseRegistration(const LanguageProblem& p, double lambda) {
  const int S = p.num_superg;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(S, S), rhs = Eigen::MatrixXd::Zero(S, p.feature_dim);
  double n = 0;
  for (const LanguageViewTargets& v : p.views) {
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(v.weights.rows(), S);
    Eigen::MatrixXd T(v.weights.rows(), p.feature_dim);
    for (int r = 0; r < v.weights.rows(); ++r) {
      for (uint32_t k = v.weights.offsets[r]; k < v.weights.offsets[r + 1]; ++k)
        W(r, v.weights.superg[k]) += v.weights.weight[k];
      T.row(r) = v.targets.row(v.target_of_row[r]).cast<double>();
    }
    A += W.transpose() * W;
    rhs += W.transpose() * T;
    n += v.weights.rows();
  }
  const RowMatrix<double> average = AverageFeatures(p);
  A = A / n + lambda * Eigen::MatrixXd::Identity(S, S);
  rhs = rhs / n + lambda * Eigen::MatrixXd(average);
  RowMatrix<double> F = A.ldlt().solve(rhs);
  NormaliseRows(&F);
  return F;
}

TEST(RegisterFeatures, SolvesTheNormalEquations) {
  const LanguageProblem p = RandomProblem(7, 3, 8);
  for (double lambda : {1e-4, 1e-2, 1.0}) {
    RegistrationStats stats;
    const RowMatrix<double> F = RegisterFeatures(p, lambda, &stats);
    EXPECT_LT((F - DenseRegistration(p, lambda)).cwiseAbs().maxCoeff(), 1e-9)
        << "lambda " << lambda;
    EXPECT_EQ(stats.supervised_pixels, 180);
    EXPECT_GT(stats.factor_nonzeros, 0);
  }
}

TEST(RegisterFeatures, RecoversFeaturesThatExplainTheTargetsExactly) {
  // Targets rendered from known features L (one mask per pixel), so W L = T: with a small prior
  // the registration returns L, which the average (a blur of neighbours' features) does not.
  LanguageProblem p = RandomProblem(6, 4, 8);
  RowMatrix<double> truth = RowMatrix<double>::Random(6, 8);
  truth.rowwise().normalize();
  for (LanguageViewTargets& v : p.views) {
    v.targets = v.weights.Apply(RowMatrix<float>(truth.cast<float>()));
    for (int r = 0; r < v.weights.rows(); ++r) v.target_of_row[r] = r;
  }
  const RowMatrix<double> F = RegisterFeatures(p, 1e-8);
  EXPECT_LT((F - truth).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT((AverageFeatures(p) - truth).cwiseAbs().maxCoeff(), 1e-2);
}

TEST(RegisterFeatures, ALargePriorGivesTheAverage) {
  const LanguageProblem p = RandomProblem(7, 3, 8);
  EXPECT_LT((RegisterFeatures(p, 1e8) - AverageFeatures(p)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(RegisterFeatures, LeavesUnseenSuperGsZero) {
  LanguageProblem p = RandomProblem(5, 2, 8);
  p.num_superg = 8;  // SuperGs 5 to 7 are in no view
  for (LanguageViewTargets& v : p.views) v.weights.num_superg = 8;
  const RowMatrix<double> F = RegisterFeatures(p, 1e-3);
  EXPECT_EQ(F.bottomRows(3).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NEAR(F.row(0).norm(), 1.0, 1e-12);
}

TEST(RegistrationLanguage, WritesUnitFeaturesAndItsSolverNumbers) {
  const LanguageProblem p = RandomProblem(7, 3, 8);
  Config config;
  config.Set("stage3.method", "registration", "test");
  RegistrationLanguage method(config);
  ParameterStore out;
  const double loss = method.Fit(p, &out);
  EXPECT_GT(loss, 0.0);
  EXPECT_LT(loss, 1.0);
  EXPECT_EQ(out.Get(LanguageField::kFeatures).rows, 7);
  bool has_factor = false;
  for (const auto& [key, value] : method.Diagnostics())
    has_factor |= key == "factor_nonzeros" && value > 0;
  EXPECT_TRUE(has_factor);
}

TEST(RegistrationLanguage, RefusesANonPositivePrior) {
  Config config;
  config.Set("stage3.registration_lambda", "0", "test");
  testing::ExpectError([&] { RegistrationLanguage method(config); }, "stage3.registration_lambda",
                       "> 0");
}

}  // namespace
}  // namespace sg
