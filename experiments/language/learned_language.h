// The paper's stage 3 (`stage3.method: learned`): per-SuperG latents and the decoder F_L
// (core/model/language_field.h) trained with Adam on the cosine loss of one sampled training view
// per step (losses/language_cost.h), learning rate stage3.lr annealed exponentially by
// stage3.lr_final_factor over stage3.iterations.
#pragma once

#include "experiments/language/language_method.h"

namespace sg {

class LearnedLanguage : public LanguageMethod {
 public:
  explicit LearnedLanguage(const Config& config);  // a bad stage3.init setting fails here
  double Fit(const LanguageProblem& problem, ParameterStore* out) override;

 private:
  Config config_;
};

}  // namespace sg
