#include "core/heap_policy.h"
#include "experiments/cli/commands.h"

int main(int argc, char** argv) {
  sg::KeepFreedMemoryInHeap();
  return sg::cli::Main(argc, argv);
}
