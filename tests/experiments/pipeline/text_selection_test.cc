// SelectByRelevance's two modes on a hand-made SuperG scene (no training).
#include <gtest/gtest.h>

#include "core/error.h"
#include "experiments/pipeline/query.h"

namespace sg {
namespace {

// SuperG 0 is an instance of its own with almost no stage-3 support and the highest relevance;
// SuperGs 1-3 form instance 1, well supported and a little less relevant; SuperG 4 is instance 2.
void MakeScene(LanguageScene* scene) {
  SuperGSet& g = scene->run.superg;
  g.num_superg = 5;
  g.num_instances = 3;
  g.instance_of_superg = {0, 1, 1, 1, 2};
  g.superg_of_anchor = {0, 1, 1, 2, 3, 4, 4};
  scene->support = {1, 100, 100, 100, 100};
}

// The scene holds move-only model stores, so each test builds its own.
struct Scene : LanguageScene {
  Scene() { MakeScene(this); }
};

TEST(TextSelection, SuperGModeTakesTheMostRelevantSuperGsGroup) {
  const TextSelection s = SelectByRelevance(Scene(), {0.9f, 0.7f, 0.72f, 0.7f, 0.3f});
  EXPECT_EQ(s.superg, 0);
  EXPECT_EQ(s.instance, 0);
  EXPECT_EQ(s.superg_count, 1);
  EXPECT_EQ(s.keep_anchor, (std::vector<uint8_t>{1, 0, 0, 0, 0, 0, 0}));
}

TEST(TextSelection, InstanceModeWeighsRelevanceBySupport) {
  SelectionOptions o;
  o.mode = "instance";
  const TextSelection s = SelectByRelevance(Scene(), {0.9f, 0.7f, 0.72f, 0.7f, 0.3f}, o);
  EXPECT_EQ(s.instance, 1);
  EXPECT_EQ(s.superg, 2);  // the group's most relevant SuperG
  EXPECT_FLOAT_EQ(s.relevance, 0.72f);
  EXPECT_EQ(s.superg_count, 3);
  EXPECT_EQ(s.keep_anchor, (std::vector<uint8_t>{0, 1, 1, 1, 1, 0, 0}));
  // Enough support makes the single SuperG win again: its mean is then close to its 0.9.
  Scene supported;
  supported.support[0] = 1000;
  EXPECT_EQ(SelectByRelevance(supported, {0.9f, 0.7f, 0.72f, 0.7f, 0.3f}, o).instance, 0);
  // Without recorded support (older checkpoints) every SuperG weighs one: the single SuperG's
  // (0.5 + 0.9) / 2 then beats the group's (0.5 + 2.12) / 4.
  Scene unsupported;
  unsupported.support.clear();
  EXPECT_EQ(SelectByRelevance(unsupported, {0.9f, 0.7f, 0.72f, 0.7f, 0.3f}, o).instance, 0);
}

TEST(TextSelection, AllAboveListsEveryPassingGroupMostRelevantFirst) {
  const std::vector<float> relevance = {0.9f, 0.7f, 0.72f, 0.7f, 0.3f};
  const std::vector<TextSelection> groups = SelectAllAbove(Scene(), relevance, 0.6f);
  ASSERT_EQ(groups.size(), 2u);  // instance 2's best is 0.3
  EXPECT_EQ(groups[0].instance, 0);
  EXPECT_EQ(groups[0].superg, 0);
  EXPECT_EQ(groups[0].keep_anchor, (std::vector<uint8_t>{1, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(groups[1].instance, 1);
  EXPECT_EQ(groups[1].superg, 2);  // the group's most relevant SuperG
  EXPECT_FLOAT_EQ(groups[1].relevance, 0.72f);
  EXPECT_EQ(groups[1].superg_count, 3);
  EXPECT_EQ(groups[1].keep_anchor, (std::vector<uint8_t>{0, 1, 1, 1, 1, 0, 0}));
  // The first group is what the superg mode selects.
  EXPECT_EQ(groups[0].keep_anchor, SelectByRelevance(Scene(), relevance).keep_anchor);
  EXPECT_EQ(SelectAllAbove(Scene(), relevance, 0.2f).size(), 3u);
  EXPECT_TRUE(SelectAllAbove(Scene(), relevance, 0.9f).empty());  // strictly above
  EXPECT_THROW(SelectAllAbove(Scene(), {0.9f}, 0.5f), Error);
}

TEST(TextSelection, RejectsBadOptions) {
  SelectionOptions o;
  o.mode = "best";
  EXPECT_THROW(SelectByRelevance(Scene(), {0.9f, 0.7f, 0.72f, 0.7f, 0.3f}, o), Error);
  o.mode = "instance";
  o.prior_support = 0;
  EXPECT_THROW(SelectByRelevance(Scene(), {0.9f, 0.7f, 0.72f, 0.7f, 0.3f}, o), Error);
  EXPECT_THROW(SelectByRelevance(Scene(), {0.9f}), Error);
}

}  // namespace
}  // namespace sg
