#include "core/model/superg_weights.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "core/model/stage1_renderer.h"
#include "tests/expect_error.h"
#include "tests/small_stage1_model.h"

namespace sg {
namespace {

using testing::ExpectError;

TEST(SuperGWeights, ApplyIsTheSparseProductAndBytesCountEveryArray) {
  // Row 0 (pixel 3): 0.5 of SuperG 0 and 0.25 of SuperG 2; row 1 (pixel 7): all of SuperG 1.
  SuperGWeights w;
  w.width = 4;
  w.height = 2;
  w.num_superg = 3;
  w.pixels = {3, 7};
  w.offsets = {0, 2, 3};
  w.superg = {0, 2, 1};
  w.weight = {0.5f, 0.25f, 1.0f};
  RowMatrix<double> values(3, 2);
  values << 1, 2,  //
      10, 20,      //
      100, 200;
  const RowMatrix<double> out = w.Apply(values);
  ASSERT_EQ(out.rows(), 2);
  // 0.5 (1, 2) + 0.25 (100, 200) = (25.5, 51); (10, 20).
  EXPECT_DOUBLE_EQ(out(0, 0), 25.5);
  EXPECT_DOUBLE_EQ(out(0, 1), 51.0);
  EXPECT_DOUBLE_EQ(out(1, 0), 10.0);
  EXPECT_DOUBLE_EQ(out(1, 1), 20.0);
  // 2 pixels + 3 offsets + 3 SuperGs + 3 weights, 4 bytes each.
  EXPECT_EQ(w.bytes(), 44u);
  ExpectError([&] { w.Apply(RowMatrix<double>(2, 2)); }, "SuperGWeights::Apply",
              "one row of values per SuperG");
}

TEST(SuperGWeights, StrongestTakesTheLargestWeightAndTheSmallerIdOnTies) {
  SuperGWeights w;
  w.width = 4;
  w.height = 1;
  w.num_superg = 4;
  w.pixels = {0, 1, 2};
  w.offsets = {0, 3, 5, 6};
  w.superg = {0, 2, 3, 1, 3, 2};
  w.weight = {0.1f, 0.4f, 0.2f, 0.3f, 0.3f, 0.0f};
  EXPECT_EQ(w.Strongest(0), 2);
  EXPECT_EQ(w.Strongest(1), 1);   // a tie
  EXPECT_EQ(w.Strongest(2), -1);  // no weight
}

// Anchor i in SuperG i % 3.
AnchorAssociation ThreeSuperGs(int anchors) {
  std::vector<int> of_anchor;
  for (int i = 0; i < anchors; ++i) of_anchor.push_back(i % 3);
  return AnchorAssociation::Hard(of_anchor);
}

// Anchor i shared by SuperGs i % 3 (weight 0.6) and (i + 1) % 3 (0.3), and (i + 2) % 3 (0.1)
// for even i; odd anchors leave the third slot unused (0.7, 0.3).
AnchorAssociation SoftThreeSuperGs(int anchors) {
  AnchorAssociation a;
  a.k = 3;
  for (int i = 0; i < anchors; ++i) {
    const bool even = i % 2 == 0;
    a.superg.insert(a.superg.end(), {i % 3, (i + 1) % 3, even ? (i + 2) % 3 : -1});
    a.weight.insert(a.weight.end(), {even ? 0.6f : 0.7f, 0.3f, even ? 0.1f : 0.0f});
  }
  return a;
}

// Hard and soft: W F is the render of the anchors carrying their association's blend of F.
class RenderSuperGWeightsTest : public ::testing::TestWithParam<bool> {};

TEST_P(RenderSuperGWeightsTest, RowsAreSortedAndTheMapReproducesTheRender) {
  const testing::SmallStage1Model m(1);
  const AnchorAssociation association =
      GetParam() ? SoftThreeSuperGs(m.anchors()) : ThreeSuperGs(m.anchors());
  association.Check(m.anchors(), 3, "test association");
  const SuperGWeights w = RenderSuperGWeights(m.store, association, 3, m.camera);
  EXPECT_EQ(w.width, m.camera.width);
  EXPECT_EQ(w.num_superg, 3);
  ASSERT_GT(w.rows(), 50);
  ASSERT_EQ(w.offsets.size(), static_cast<size_t>(w.rows()) + 1);
  EXPECT_EQ(w.offsets.back(), w.entries());
  for (int r = 0; r < w.rows(); ++r) {
    if (r > 0) {
      EXPECT_LT(w.pixels[r - 1], w.pixels[r]);
    }
    ASSERT_LT(w.offsets[r], w.offsets[r + 1]) << "row " << r << " has no entry";
    for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k) {
      EXPECT_GT(w.weight[k], 0.0f);
      if (k > w.offsets[r]) {
        EXPECT_LT(w.superg[k - 1], w.superg[k]);  // merged per SuperG
      }
    }
  }

  // W F is the render of the anchors carrying sum_j A_ij F_j; each row's weights sum to the
  // rendered alpha, and pixels without a row are empty.
  RowMatrix<float> F(3, 2);
  F << 1, -2,   //
      0.5f, 3,  //
      -1, 0.25f;
  RowMatrix<float> of_anchor_values = RowMatrix<float>::Zero(m.anchors(), 2);
  for (int i = 0; i < m.anchors(); ++i)
    for (int c = 0; c < association.k; ++c)
      if (association.superg[i * association.k + c] >= 0)
        of_anchor_values.row(i) += association.weight[i * association.k + c] *
                                   F.row(association.superg[i * association.k + c]);
  std::vector<float> alpha;
  const std::vector<float> render =
      RenderAnchorValues(m.store, m.camera, of_anchor_values, nullptr, nullptr, &alpha);
  const RowMatrix<float> mapped = w.Apply(F);
  RowMatrix<float> ones = RowMatrix<float>::Ones(3, 1);
  const RowMatrix<float> sums = w.Apply(ones);
  const size_t plane = static_cast<size_t>(m.camera.width) * m.camera.height;
  std::vector<uint8_t> has_row(plane, 0);
  for (int r = 0; r < w.rows(); ++r) {
    const int p = w.pixels[r];
    has_row[p] = 1;
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(mapped(r, c), render[c * plane + p], 1e-4) << p;
    EXPECT_NEAR(sums(r, 0), alpha[p], 1e-5) << p;
  }
  for (size_t p = 0; p < plane; ++p)
    if (!has_row[p]) {
      EXPECT_EQ(alpha[p], 0.0f) << p;
    }
}

INSTANTIATE_TEST_SUITE_P(HardAndSoft, RenderSuperGWeightsTest, ::testing::Bool());

TEST(RenderSuperGWeights, PixelMaskKeepsOnlyItsRowsUnchanged) {
  const testing::SmallStage1Model m(2);
  const AnchorAssociation of_anchor = ThreeSuperGs(m.anchors());
  const SuperGWeights all = RenderSuperGWeights(m.store, of_anchor, 3, m.camera);
  cv::Mat mask = cv::Mat::zeros(m.camera.height, m.camera.width, CV_8U);
  mask(cv::Rect(0, 0, m.camera.width / 2, m.camera.height)).setTo(1);
  const SuperGWeights left = RenderSuperGWeights(m.store, of_anchor, 3, m.camera, mask);
  int expected_rows = 0;
  for (int r = 0; r < all.rows(); ++r) {
    const int p = all.pixels[r];
    if (!mask.data[p]) continue;
    ASSERT_LT(expected_rows, left.rows());
    const int q = expected_rows++;
    ASSERT_EQ(left.pixels[q], p);
    ASSERT_EQ(left.offsets[q + 1] - left.offsets[q], all.offsets[r + 1] - all.offsets[r]);
    for (uint32_t k = 0; k < all.offsets[r + 1] - all.offsets[r]; ++k) {
      EXPECT_EQ(left.superg[left.offsets[q] + k], all.superg[all.offsets[r] + k]);
      EXPECT_EQ(left.weight[left.offsets[q] + k], all.weight[all.offsets[r] + k]);
    }
  }
  EXPECT_EQ(left.rows(), expected_rows);
  EXPECT_GT(expected_rows, 0);
  EXPECT_LT(expected_rows, all.rows());
}

TEST(RenderSuperGWeights, RejectsBadAssignmentsAndMasks) {
  const testing::SmallStage1Model m(1);
  const AnchorAssociation of_anchor = ThreeSuperGs(m.anchors());
  ExpectError(
      [&] {
        RenderSuperGWeights(m.store, AnchorAssociation::Hard({0, 1}), 3, m.camera);
      },
      "RenderSuperGWeights", "one row of associated SuperGs per anchor");
  ExpectError(
      [&] {
        RenderSuperGWeights(m.store, of_anchor, 3, m.camera,
                            cv::Mat::zeros(m.camera.height, m.camera.width, CV_32F));
      },
      "CV_8U at the camera's size");
  ExpectError(
      [&] { RenderSuperGWeights(m.store, of_anchor, 3, m.camera, cv::Mat::zeros(3, 3, CV_8U)); },
      "CV_8U at the camera's size");
  // SuperG 2 is drawn but only 2 SuperGs are declared.
  ExpectError([&] { RenderSuperGWeights(m.store, of_anchor, 2, m.camera); }, "out of range");
}

}  // namespace
}  // namespace sg
