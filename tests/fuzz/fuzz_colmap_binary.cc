// Fuzz target: COLMAP's binary model (cameras.bin, images.bin, points3D.bin, split at "\n@@@\n").
#include "core/io/colmap.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFiles(data, size, {"cameras.bin", "images.bin", "points3D.bin"},
                             [](const std::filesystem::path& dir) { sg::ReadColmapBinary(dir); });
}
