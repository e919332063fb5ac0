#include "losses/costs/language_cost.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "core/error.h"
#include "tests/gradient_check.h"
#include "tests/random_language_view.h"
#include "tests/small_stage1_model.h"

namespace sg {
namespace {

struct Field {
  LanguageFieldShape shape{4, 6, 8};
  ParameterStore store;
  explicit Field(int S) {
    RowMatrix<float> centres(S, 3);
    std::mt19937 g(5);
    std::uniform_real_distribution<float> u(-2, 3);
    for (int k = 0; k < centres.size(); ++k) centres.data()[k] = u(g);
    std::mt19937_64 rng(3);
    LanguageField::AddTensors(centres, shape, rng, &store);
    // Larger latents than the initialisation, so that the ReLU units are spread out.
    const TensorView latent = store.Get(LanguageField::kLatent);
    std::normal_distribution<double> n(0, 1);
    for (int64_t k = 0; k < latent.size(); ++k) latent.data[k] = n(rng);
  }
  std::vector<const double*> Blocks() const {
    std::vector<const double*> b;
    for (const std::string& name : LanguageField::TensorNames()) b.push_back(store.Get(name).data);
    return b;
  }
  RowMatrix<double> Features(int S) const {
    LanguageDecoding<double> d;
    const std::vector<const double*> b = Blocks();
    DecodeLanguage<double>(shape, S, b[0], b.data() + 1, store.Get(LanguageField::kPosition).data,
                           &d);
    return d.features;
  }
};

TEST(LanguageCosineCost, GradientCheckerAgrees) {
  const int S = 7;
  const LanguageViewTargets view = RandomView(S, 40, 3, 8, 1);
  Field field(S);
  const LanguageCosineCost cost(view, field.shape, field.store.Get(LanguageField::kPosition).data,
                                true);
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;  // small: the ReLU kinks
  testing::ExpectGradientCheckerAgrees(cost, field.Blocks(), numeric, 1e-5, 1e-9);
}

// The Gram-matrix evaluation equals forming every pixel's blended feature and its cosine; the
// float path agrees with the double one.
TEST(LanguageCosineCost, EqualsThePerPixelCosineLoss) {
  const int S = 9;
  const LanguageViewTargets view = RandomView(S, 300, 4, 8, 2);
  Field field(S);
  const RowMatrix<double> F = field.Features(S);
  const RowMatrix<double> blended = view.weights.Apply<double>(F);
  double direct = 0;
  for (int r = 0; r < view.weights.rows(); ++r)
    direct += 1 - blended.row(r).dot(view.targets.row(view.target_of_row[r]).cast<double>()) /
                      blended.row(r).norm();
  direct /= view.weights.rows();
  EXPECT_NEAR(LanguageCosineCost::Loss(view, F), direct, 1e-12);
  const std::vector<const double*> blocks = field.Blocks();
  for (bool precise : {true, false}) {
    const LanguageCosineCost cost(view, field.shape, field.store.Get(LanguageField::kPosition).data,
                                  precise);
    double residual = 0;
    ASSERT_TRUE(cost.Evaluate(blocks.data(), &residual, nullptr));
    EXPECT_NEAR(0.5 * residual * residual, direct, precise ? 1e-10 : 1e-5);
  }
}

// The pair values kept one per pair (as at large S) give the dense form's loss and gradients bit
// for bit, in float and double, with R large enough for several row chunks; the pairs are those of
// the view's pixels, each row ascending.
TEST(LanguageCosineCost, PerPairValuesEqualTheDenseOnes) {
  const int S = 400;
  const LanguageViewTargets view = RandomView(S, 9000, 5, 8, 6);
  const SuperGPairs pairs(view.weights);
  ASSERT_EQ(pairs.superg(), S);
  for (int j = 0; j < S; ++j) {
    EXPECT_TRUE(std::is_sorted(pairs.cols.begin() + pairs.offsets[j],
                               pairs.cols.begin() + pairs.offsets[j + 1]));
  }
  EXPECT_LT(pairs.size(), size_t(S) * S);  // not every pair shares a pixel
  for (int r = 0; r < view.weights.rows(); r += 97)
    for (uint32_t a = view.weights.offsets[r]; a < view.weights.offsets[r + 1]; ++a)
      for (uint32_t k = view.weights.offsets[r]; k < view.weights.offsets[r + 1]; ++k) {
        const int j = view.weights.superg[a], m = view.weights.superg[k];
        EXPECT_TRUE(std::binary_search(pairs.cols.begin() + pairs.offsets[j],
                                       pairs.cols.begin() + pairs.offsets[j + 1], m));
      }
  Field field(S);
  const std::vector<const double*> blocks = field.Blocks();
  const double* position = field.store.Get(LanguageField::kPosition).data;
  for (bool precise : {true, false}) {
    SCOPED_TRACE(precise ? "double" : "float");
    std::vector<std::vector<double>> gradients[2];
    double residual[2];
    for (int sparse : {0, 1}) {
      const LanguageCosineCost cost(view, field.shape, position, precise,
                                    sparse ? 0 : SuperGPairs::kDenseLimit);
      std::vector<double*> out;
      for (size_t b = 0; b < cost.parameter_block_sizes().size(); ++b) {
        gradients[sparse].emplace_back(cost.parameter_block_sizes()[b]);
        out.push_back(gradients[sparse].back().data());
      }
      ASSERT_TRUE(cost.Evaluate(blocks.data(), &residual[sparse], out.data()));
    }
    EXPECT_EQ(residual[0], residual[1]);
    for (size_t b = 0; b < gradients[0].size(); ++b) EXPECT_EQ(gradients[0][b], gradients[1][b]);
  }
}

// W rendered from a model, through the hard assignment and through a soft association of the same
// anchors: both costs agree with their numeric derivatives, and the soft map blends more SuperGs.
TEST(LanguageCosineCost, GradientCheckerAgreesOnRenderedSoftAndHardWeights) {
  const int S = 4;
  const testing::SmallStage1Model m(3, 10);
  std::vector<int> of_anchor;
  AnchorAssociation soft;
  soft.k = 2;
  for (int i = 0; i < m.anchors(); ++i) {
    of_anchor.push_back(i % S);
    soft.superg.insert(soft.superg.end(), {i % S, (i + 1) % S});
    soft.weight.insert(soft.weight.end(), {0.65f, 0.35f});
  }
  size_t entries[2] = {0, 0};
  for (const bool is_soft : {false, true}) {
    LanguageViewTargets view;
    view.weights = RenderSuperGWeights(m.store, is_soft ? soft : AnchorAssociation::Hard(of_anchor),
                                       S, m.camera);
    ASSERT_GT(view.weights.rows(), 20);
    entries[is_soft] = view.weights.entries();
    std::mt19937 rng(4);
    std::normal_distribution<float> n(0, 1);
    view.targets.resize(3, 8);
    for (int k = 0; k < view.targets.size(); ++k) view.targets.data()[k] = n(rng);
    view.targets.rowwise().normalize();
    for (int r = 0; r < view.weights.rows(); ++r) view.target_of_row.push_back(r % 3);
    Field field(S);
    const LanguageCosineCost cost(view, field.shape, field.store.Get(LanguageField::kPosition).data,
                                  true);
    ceres::NumericDiffOptions numeric;
    numeric.ridders_relative_initial_step_size = 1e-6;
    SCOPED_TRACE(is_soft ? "soft" : "hard");
    testing::ExpectGradientCheckerAgrees(cost, field.Blocks(), numeric, 1e-5, 1e-9);
  }
  EXPECT_GT(entries[1], entries[0]);
}

TEST(LanguageFeatureFitCost, GradientCheckerAgreesAndZeroRowsAreLeftOut) {
  const int S = 6;
  Field field(S);
  RowMatrix<double> target = RowMatrix<double>::Random(S, field.shape.out);
  target.rowwise().normalize();
  target.row(2).setZero();  // a SuperG no pixel sees
  const double* position = field.store.Get(LanguageField::kPosition).data;
  const LanguageFeatureFitCost cost(target, field.shape, position);
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-6;
  testing::ExpectGradientCheckerAgrees(cost, field.Blocks(), numeric, 1e-5, 1e-9);
  const RowMatrix<double> F = field.Features(S);
  double expected = 0;
  for (int j = 0; j < S; ++j)
    if (j != 2) expected += 1 - F.row(j).dot(target.row(j));
  double r = 0;
  const std::vector<const double*> blocks = field.Blocks();
  ASSERT_TRUE(cost.Evaluate(blocks.data(), &r, nullptr));
  EXPECT_NEAR(0.5 * r * r, expected / (S - 1), 1e-10);
}

TEST(LanguageCosineCost, RefusesMismatchedTargets) {
  LanguageViewTargets view = RandomView(4, 10, 2, 8, 3);
  Field field(4);
  view.target_of_row.pop_back();
  const double* position = field.store.Get(LanguageField::kPosition).data;
  EXPECT_THROW(LanguageCosineCost(view, field.shape, position), sg::Error);
}

}  // namespace
}  // namespace sg
