// The main of every benchmark program: the heap policy of `supergseg` (core/heap_policy.h), so
// that buffers are reused as they are in training, then Google Benchmark's own main.
#pragma once

#include <benchmark/benchmark.h>

#include "core/heap_policy.h"

#define SG_BENCHMARK_MAIN()                                           \
  int main(int argc, char** argv) {                                   \
    sg::KeepFreedMemoryInHeap();                                      \
    benchmark::Initialize(&argc, argv);                               \
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1; \
    benchmark::RunSpecifiedBenchmarks();                              \
    benchmark::Shutdown();                                            \
    return 0;                                                         \
  }
