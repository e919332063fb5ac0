// The registry of stage-3 language-field methods (config key stage3.method).
#pragma once

#include <functional>
#include <memory>

#include "core/registry.h"

namespace sg {

class LanguageMethod;  // defined with the stage-3 pipeline
using LanguageMethodFactory = std::function<std::unique_ptr<LanguageMethod>()>;
using LanguageMethodRegistry = Registry<LanguageMethodFactory>;

const LanguageMethodRegistry& LanguageMethods();

}  // namespace sg
