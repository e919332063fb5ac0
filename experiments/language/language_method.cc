#include "experiments/language/language_method.h"

#include "core/error.h"
#include "experiments/language/average_language.h"
#include "experiments/language/learned_language.h"
#include "experiments/language/registration_language.h"

namespace sg {

void LanguageMethod::SetCheckpoints(LoopCheckpoints checkpoints) {
  if (checkpoints.resuming())
    throw Error("--resume", "this stage3.method has no training loop to resume");
}

const LanguageMethodRegistry& LanguageMethods() {
  static const LanguageMethodRegistry registry = [] {
    LanguageMethodRegistry r("language method");
    r.Add("learned", "per-SuperG latent + F_L trained with the cosine loss (paper stage 3)",
          [](const Config& c) { return std::make_unique<LearnedLanguage>(c); });
    r.Add("average",
          "visibility-weighted mean of the CLIP targets each SuperG is drawn into (no training)",
          [](const Config&) { return std::make_unique<AverageLanguage>(); });
    r.Add("registration",
          "closed-form sparse least squares on the frozen pixel-to-SuperG weights (CHOLMOD)",
          [](const Config& c) { return std::make_unique<RegistrationLanguage>(c); });
    return r;
  }();
  return registry;
}

}  // namespace sg
