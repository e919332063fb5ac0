// C = A B on raw row-major arrays in register blocks, compiled for the build machine's SIMD: the
// small products of the stage-1 decoders and of the clustering network, which Eigen (built for
// SSE2) runs about 5x slower. Free of Eigen: Eigen code built for two instruction sets in one
// program shares template instantiations whose buffer sizes depend on the packet size, and the
// linker keeps only one of each.
#pragma once

#include <cstdint>

namespace sg {

// C = A B (or C += A B when `accumulate`), C rows x cols with row stride ldc, B depth x cols with
// row stride ldb, and A(r, d) = a[r * a_row + d * a_depth]: a row-major A has (lda, 1), the
// transpose of a row-major matrix (1, lda).
template <typename S>
void MultiplyAdd(int rows, int cols, int depth, const S* a, int64_t a_row, int64_t a_depth,
                 const S* b, int64_t ldb, S* c, int64_t ldc, bool accumulate);

}  // namespace sg
