// Fuzz target: ScanNet's files, the same bytes as a 4x4 pose or intrinsic matrix, as
// scannetv2-labels.combined.tsv and as a vh_clean_2 mesh (any binary PLY vertex table).
#include "core/io/scannet.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sg::fuzz::ReadFile(data, size, "pose.txt",
                     [](const std::filesystem::path& p) { sg::ReadScanNetIntrinsics(p); });
  sg::fuzz::ReadFile(data, size, "labels.tsv",
                     [](const std::filesystem::path& p) { sg::ReadScanNetLabelTsv(p); });
  return sg::fuzz::ReadFile(data, size, "scene_vh_clean_2.ply",
                            [](const std::filesystem::path& p) { sg::ReadScanNetMesh(p); });
}
