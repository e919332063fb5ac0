// The registry of stage-1 loss plugins (`stage1.losses`): name -> factory of a ViewLoss
// (losses/view_loss.h) built from the run's config.
#pragma once

#include <functional>
#include <memory>

#include "core/registry.h"
#include "losses/plugins/view_loss.h"

namespace sg {

struct LossContext {
  const Config& config;
};
using LossFactory = std::function<std::unique_ptr<ViewLoss>(const LossContext&)>;
using LossRegistry = Registry<LossFactory>;

// All loss plugins: the project's are registered in loss_registry.cc (the one place to add a line
// for a new loss of the project); code outside it (a test, a user's own library) adds its losses
// with RegisterLoss before configs are validated. Registration is not thread-safe.
const LossRegistry& Losses();
void RegisterLoss(const std::string& name, const std::string& description, LossFactory factory);

// The losses named in `stage1.losses`, built from the config; unknown names are an error naming
// the key and listing the valid ones, and so is a name given twice.
std::vector<std::unique_ptr<ViewLoss>> MakeStage1Losses(const Config& config);

}  // namespace sg
