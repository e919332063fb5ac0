// Fuzz target: COLMAP's text model (cameras.txt, images.txt, points3D.txt, split at "\n@@@\n").
#include "core/io/colmap.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFiles(data, size, {"cameras.txt", "images.txt", "points3D.txt"},
                             [](const std::filesystem::path& dir) { sg::ReadColmapText(dir); });
}
