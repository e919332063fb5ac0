#include "losses/plugins/loss_registry.h"

#include <gtest/gtest.h>

#include "core/config/config.h"
#include "tests/expect_error.h"

namespace sg {
namespace {

using testing::ExpectError;

TEST(LossRegistry, BuildsTheConfiguredLossesInOrderWithTheirWeights) {
  Config config;
  config.Set("stage1.losses", "[hierarchical_contrastive, photometric]", "test");
  config.Set("stage1.lambda_hier", "0.25", "test");
  const std::vector<std::unique_ptr<ViewLoss>> losses = MakeStage1Losses(config);
  ASSERT_EQ(losses.size(), 2u);
  EXPECT_EQ(losses[0]->name(), "hierarchical_contrastive");
  EXPECT_TRUE(losses[0]->needs_masks());
  EXPECT_DOUBLE_EQ(losses[0]->weight(), 0.25);
  EXPECT_EQ(losses[1]->name(), "photometric");
  EXPECT_FALSE(losses[1]->needs_masks());
}

TEST(LossRegistry, AnUnknownNameIsAnErrorThatListsTheValidOnesAndSuggestsTheNearest) {
  Config config;
  config.Set("stage1.losses", "[photometric, instance_contrastve]", "test");
  ExpectError([&] { MakeStage1Losses(config); }, "stage1.losses",
              "unknown loss 'instance_contrastve'",
              "photometric, instance_contrastive, hierarchical_contrastive",
              "did you mean 'instance_contrastive'?");
  config.Set("stage1.losses", "[zzz]", "test");
  try {
    MakeStage1Losses(config);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).find("did you mean"), std::string::npos) << e.what();
  }
}

TEST(LossRegistry, ANameListedTwiceIsAnError) {
  Config config;
  config.Set("stage1.losses", "[photometric, photometric]", "test");
  ExpectError([&] { MakeStage1Losses(config); }, "stage1.losses", "'photometric' is listed twice");
}

}  // namespace
}  // namespace sg
