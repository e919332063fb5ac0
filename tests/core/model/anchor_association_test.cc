#include "core/model/anchor_association.h"

#include <gtest/gtest.h>

#include "tests/expect_error.h"

namespace sg {
namespace {

using testing::ExpectError;

TEST(AnchorAssociation, HardIsOneSuperGOfWeightOne) {
  const AnchorAssociation a = AnchorAssociation::Hard({2, 0, 1});
  EXPECT_EQ(a.k, 1);
  EXPECT_EQ(a.anchors(), 3);
  EXPECT_EQ(a.weight, std::vector<float>({1, 1, 1}));
  EXPECT_EQ(a.Strongest(), std::vector<int>({2, 0, 1}));
  a.Check(3, 3, "hard");
  ExpectError([&] { a.Check(3, 2, "hard"); }, "hard", "bad candidate SuperG or weight at anchor 0");
  ExpectError([&] { a.Check(4, 3, "hard"); }, "hard", "expected 4 anchors x 1");
}

TEST(AnchorAssociation, StrongestTakesTheFirstOfEqualWeightsAndCheckNamesTheBadRow) {
  AnchorAssociation a;
  a.k = 2;
  a.superg = {3, 1, 0, 2, 1, -1};
  a.weight = {0.5f, 0.5f, 0.2f, 0.8f, 1.0f, 0.0f};
  EXPECT_EQ(a.Strongest(), std::vector<int>({3, 2, 1}));
  a.Check(3, 4, "soft");
  a.weight[5] = 0.1f;  // an unused slot with weight
  ExpectError([&] { a.Check(3, 4, "soft"); }, "soft", "at anchor 2");
  a.weight[5] = 0;
  a.weight[3] = 0.7f;
  ExpectError([&] { a.Check(3, 4, "soft"); }, "soft", "weights of anchor 1 sum to 0.9");
}

}  // namespace
}  // namespace sg
