// Fuzz target: text_features.json (name -> CLIP text embedding).
#include "core/io/text_features.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFile(data, size, "text_features.json",
                            [](const std::filesystem::path& p) { sg::ReadTextFeaturesJson(p); });
}
