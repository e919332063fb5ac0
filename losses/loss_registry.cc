#include "losses/loss_registry.h"

#include <ceres/cost_function.h>

namespace sg {
namespace {

LossRegistry MakeLossRegistry() {
  LossRegistry r("loss");
  r.AddPlanned("photometric",
               "0.8 L1 + 0.2 D-SSIM on RGB plus the Scaffold-GS volume term (the 3DGS cost itself is "
               "losses/photometric_cost.h, used by fit-gaussians)",
               "stage-1");
  r.AddPlanned("instance_contrastive", "paper eq. 1 on instance masks M (stage 1)", "stage-1");
  r.AddPlanned("hierarchical_contrastive", "OmniSeg3D level-wise contrast on part patches P",
               "stage-1");
  r.AddPlanned("reconstruction", "stage-2 L_recon on x, f^g and f^s", "stage-2");
  r.AddPlanned("compactness", "stage-2 L_compact", "stage-2");
  r.AddPlanned("cosine_language", "stage-3 1 - cos(L_hat, L) on masked pixels", "stage-3");
  return r;
}

}  // namespace

const LossRegistry& Losses() {
  static const LossRegistry registry = MakeLossRegistry();
  return registry;
}

}  // namespace sg
