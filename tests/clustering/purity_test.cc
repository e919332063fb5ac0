#include "clustering/purity.h"

#include <gtest/gtest.h>

#include "tests/expect_error.h"

namespace sg {
namespace {

TEST(SuperGPurity, FractionOfAnchorsInTheirSuperGsMajority) {
  // SuperG 0 holds instances {1, 1, 2}: two agree; SuperG 1 holds {3} and an unlabelled anchor.
  const SuperGAssignment a{{0, 0, 0, 1, 1}, 2};
  EXPECT_DOUBLE_EQ(SuperGPurity(a, {1, 1, 2, 3, -1}), 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(SuperGPurity(a, {4, 4, 4, 5, 5}), 1.0);
  // One SuperG over two instances of equal size: half the anchors agree whichever wins.
  EXPECT_DOUBLE_EQ(SuperGPurity({{0, 0, 0, 0}, 1}, {0, 0, 1, 1}), 0.5);
  // Per-anchor SuperGs are pure by construction.
  EXPECT_DOUBLE_EQ(SuperGPurity({{0, 1, 2}, 3}, {7, 8, 7}), 1.0);
}

TEST(SuperGPurity, HandComputedOverSeveralSuperGs) {
  // SuperG 0 holds instances {2, 2, 5, none}: 2 of its 3 labelled anchors agree with the
  // majority 2. SuperG 1 holds {7, 8, 8, 7, 8}: 3 of 5 agree with 8. SuperG 2 holds one
  // unlabelled anchor and counts for nothing. Purity = (2 + 3) / (3 + 5) = 0.625.
  const SuperGAssignment a{{0, 1, 0, 1, 2, 0, 1, 1, 0, 1}, 3};
  EXPECT_DOUBLE_EQ(SuperGPurity(a, {2, 7, 2, 8, -1, 5, 8, 7, -1, 8}), 0.625);
  // The instance ids themselves do not matter, only which anchors share one.
  EXPECT_DOUBLE_EQ(SuperGPurity(a, {20, 70, 20, 80, -1, 50, 80, 70, -1, 80}), 0.625);
}

TEST(SuperGPurity, RejectsInconsistentInput) {
  using sg::testing::ExpectError;
  ExpectError([] { SuperGPurity({{0, 0}, 1}, {0}); }, "SuperG purity", "2 assigned anchors but 1");
  ExpectError([] { SuperGPurity({{0, 2}, 2}, {0, 0}); }, "anchor 1 has SuperG 2 outside [0, 2)");
  ExpectError([] { SuperGPurity({{0, 0}, 1}, {-1, -1}); }, "no anchor has a ground-truth instance");
}

}  // namespace
}  // namespace sg
