#include <malloc.h>

#include "experiments/cli/commands.h"

int main(int argc, char** argv) {
  // Training allocates and frees the same multi-megabyte buffers (renders, their gradients, MLP
  // activations) every iteration. glibc's defaults return such blocks to the kernel with mmap /
  // munmap or trimming, so each iteration page-faults them in again (over 10 million faults and
  // about 8 % of stage 1's time on the demo). Keeping them in the heap makes reuse free.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum; larger blocks still use mmap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
  return sg::cli::Main(argc, argv);
}
