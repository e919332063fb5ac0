// Fuzz target: 3DGS PLY files (ASCII or binary little-endian header, vertex properties).
#include "core/io/ply.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFile(data, size, "point_cloud.ply",
                            [](const std::filesystem::path& p) { sg::ReadGaussianPly(p); });
}
