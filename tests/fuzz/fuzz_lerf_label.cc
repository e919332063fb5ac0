// Fuzz target: a LERF-OVS label JSON, down to the filled category masks.
#include "core/io/lerf_labels.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFile(data, size, "frame_00001.json", [](const std::filesystem::path& p) {
    const sg::LerfFrameLabel label = sg::ReadLerfLabel(p);
    if (static_cast<int64_t>(label.width) * label.height <= 4096 * 4096) label.CategoryMasks();
  });
}
