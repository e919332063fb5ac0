// Fuzz target: the .npy reader (SAM mask levels, CLIP features, ground truth).
#include "core/io/npy.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFile(data, size, "input.npy", [](const std::filesystem::path& p) {
    const sg::NpyArray a = sg::ReadNpy(p);
    a.ToFloat();
  });
}
