// How the process's heap treats freed memory, set once at the start of every program that trains
// or benchmarks.
#pragma once

namespace sg {

// Keeps freed memory in the heap for reuse instead of returning it to the kernel. Training
// allocates and frees the same large buffers (renders, their gradients, MLP activations, the
// contrastive losses' matrices) every iteration; with glibc's defaults each block above 32 MB is
// a fresh mmap, so every iteration page-faults it in again and the kernel zeroes every page:
// about 8 % of stage 1's time on the demo and 40 % of a step at 986x728, whose buffers are
// 40-100 MB each. No mmap at all (glibc caps the mmap threshold at 32 MB) and a high trim
// threshold make reuse free; the peak memory is unchanged.
void KeepFreedMemoryInHeap();

}  // namespace sg
