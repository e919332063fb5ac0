// The registry of loss plugins. A loss plugin builds the Ceres cost function of one objective for
// one training view; the context it receives (model, view, shared render cache, its config section)
// is defined by the stage that uses it.
#pragma once

#include <functional>
#include <memory>

#include "core/registry.h"

namespace ceres {
class CostFunction;
}

namespace sg {

struct LossContext;  // defined with the stage-1 pipeline
using LossFactory = std::function<std::unique_ptr<ceres::CostFunction>(const LossContext&)>;
using LossRegistry = Registry<LossFactory>;

// All loss plugins, registered in loss_registry.cc (the one place to add a line for a new loss).
const LossRegistry& Losses();

}  // namespace sg
