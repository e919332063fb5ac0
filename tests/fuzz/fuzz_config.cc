// Fuzz target: YAML configs against the project's schema; a config that reads must also read
// back from the YAML a run saves (a failure there escapes as a finding).
#include "core/config/config.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string saved;
  try {
    saved = sg::Config::FromYamlText(std::string(reinterpret_cast<const char*>(data), size),
                                     "fuzz.yaml")
                .ToYaml();
  } catch (const sg::Error&) {
    return 0;
  }
  sg::Config::FromYamlText(saved, "round trip");
  return 0;
}
