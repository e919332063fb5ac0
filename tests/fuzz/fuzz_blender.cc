// Fuzz target: Blender / NeRF-synthetic transforms JSON (only the size of the first image is read).
#include "core/io/blender.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFile(data, size, "transforms.json", [](const std::filesystem::path& p) {
    sg::BlenderOptions options;
    options.load_images = false;
    sg::ReadBlenderTransforms(p, options);
  });
}
