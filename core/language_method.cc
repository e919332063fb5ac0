#include "core/language_method.h"

namespace sg {

const LanguageMethodRegistry& LanguageMethods() {
  static const LanguageMethodRegistry registry = [] {
    LanguageMethodRegistry r("language method");
    r.AddPlanned("learned", "per-SuperG latent + F_L trained with the cosine loss (paper stage 3)",
                 "stage-3");
    r.AddPlanned("registration", "closed-form sparse least squares on frozen pixel-to-SuperG weights",
                 "language-registration");
    return r;
  }();
  return registry;
}

}  // namespace sg
