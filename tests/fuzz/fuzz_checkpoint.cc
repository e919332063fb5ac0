// Fuzz target: the project's checkpoints.
#include "core/io/checkpoint.h"
#include "core/optim/parameter_store.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return sg::fuzz::ReadFile(data, size, "stage1.ckpt", [](const std::filesystem::path& p) {
    sg::ParameterStore store;
    sg::ReadCheckpoint(p, &store);
  });
}
