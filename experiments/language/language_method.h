// Stage-3 language-field methods (config key stage3.method), picked by name like the losses and
// clustering methods. A method sees the frozen SuperGs and every training view's pixel-to-SuperG
// weights with their CLIP targets, and produces one unit 512-d feature per SuperG.
//
// Adding a method: derive from LanguageMethod, register a factory in language_method.cc, and name
// it in `stage3.method`.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/config/config.h"
#include "core/model/superg_weights.h"
#include "core/optim/loop_checkpoints.h"
#include "core/optim/parameter_store.h"
#include "core/registry.h"

namespace sg {

struct LanguageProblem {
  int num_superg = 0, feature_dim = 0;
  RowMatrix<float> centres;                // S x 3
  std::vector<LanguageViewTargets> views;  // training views with supervised pixels
};

class LanguageMethod {
 public:
  virtual ~LanguageMethod() = default;
  // Writes LanguageField::kFeatures (S x D, unit rows) into `out`, with whatever tensors of its
  // own the method keeps in checkpoint 3; returns the final mean training loss.
  virtual double Fit(const LanguageProblem& problem, ParameterStore* out) = 0;
  // Method-specific numbers of the last Fit (solver sizes, timings), recorded in
  // stage3/metrics.json.
  virtual std::vector<std::pair<std::string, double>> Diagnostics() const { return {}; }
  // Intermediate checkpoints of a method that trains (stage3.checkpoint_every, --resume), for the
  // next Fit. Methods without a training loop ignore them and refuse to resume.
  virtual void SetCheckpoints(LoopCheckpoints checkpoints);
};

using LanguageMethodFactory = std::function<std::unique_ptr<LanguageMethod>(const Config&)>;
using LanguageMethodRegistry = Registry<LanguageMethodFactory>;

const LanguageMethodRegistry& LanguageMethods();

}  // namespace sg
