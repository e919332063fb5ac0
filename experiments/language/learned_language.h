// The paper's stage 3 (`stage3.method: learned`): per-SuperG latents and the decoder F_L
// (core/model/language_field.h) trained with Adam on the cosine loss of one sampled training view
// per step (losses/costs/language_cost.h), learning rate stage3.lr annealed exponentially by
// stage3.lr_final_factor over stage3.iterations.
#pragma once

#include <cstdint>
#include <string>
#include <utility>

#include "experiments/language/language_method.h"

namespace sg {

struct LearnedLanguageOptions {
  int latent_dim = 0, hidden = 0;      // stage3.latent_dim, stage3.mlp_hidden
  int iterations = 0;                  // stage3.iterations
  double lr = 0, lr_final_factor = 1;  // stage3.lr, stage3.lr_final_factor
  uint64_t seed = 0;                   // stage3.seed
  // stage3.init: "random", or first fit the field to the features of "average" or
  // "registration" (with stage3.registration_lambda) for init_iterations at init_lr.
  std::string init = "random";
  double registration_lambda = 0;
  int init_iterations = 0;
  double init_lr = 0;
  static LearnedLanguageOptions FromConfig(const Config& config);  // bad settings fail here
};

class LearnedLanguage : public LanguageMethod {
 public:
  explicit LearnedLanguage(const Config& config)
      : options_(LearnedLanguageOptions::FromConfig(config)) {}
  double Fit(const LanguageProblem& problem, ParameterStore* out) override;
  void SetCheckpoints(LoopCheckpoints checkpoints) override {
    checkpoints_ = std::move(checkpoints);
  }

 private:
  LearnedLanguageOptions options_;
  LoopCheckpoints checkpoints_;
};

}  // namespace sg
