#include "losses/plugins/loss_registry.h"

#include <set>

#include "core/config/config.h"
#include "losses/plugins/contrastive_losses.h"
#include "losses/plugins/photometric_loss.h"

namespace sg {
namespace {

LossRegistry MakeLossRegistry() {
  LossRegistry r("loss");
  r.Add("photometric",
        "L_RGB: 0.8 L1 + 0.2 D-SSIM plus the Scaffold-GS volume term (stage1.lambda_volume)",
        [](const LossContext& c) { return PhotometricViewLoss::FromConfig(c.config); });
  r.Add("instance_contrastive",
        "L_Ins, paper eq. 1, on the instance masks M (weight stage1.lambda_ins)",
        [](const LossContext& c) {
          return ContrastiveViewLoss::FromConfig(ContrastiveViewLoss::Field::kInstance, c.config);
        });
  r.Add("hierarchical_contrastive",
        "L_Hier, OmniSeg3D level-wise contrast on the part patches P (weight stage1.lambda_hier)",
        [](const LossContext& c) {
          return ContrastiveViewLoss::FromConfig(ContrastiveViewLoss::Field::kHierarchical,
                                                 c.config);
        });
  return r;
}

LossRegistry& MutableLosses() {
  static LossRegistry registry = MakeLossRegistry();
  return registry;
}

}  // namespace

const LossRegistry& Losses() { return MutableLosses(); }

void RegisterLoss(const std::string& name, const std::string& description, LossFactory factory) {
  MutableLosses().Add(name, description, std::move(factory));
}

std::vector<std::unique_ptr<ViewLoss>> MakeStage1Losses(const Config& config) {
  std::vector<std::unique_ptr<ViewLoss>> losses;
  std::set<std::string> seen;
  for (const std::string& name : config.GetStringList("stage1.losses")) {
    if (!seen.insert(name).second) throw Error("stage1.losses", "'" + name + "' is listed twice");
    losses.push_back(Losses().Require(name, "stage1.losses")(LossContext{config}));
  }
  return losses;
}

}  // namespace sg
