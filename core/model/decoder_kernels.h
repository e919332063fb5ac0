// The element-wise loops of the stage-1 decoders (neural_gaussians.cc; their products are
// dense_product.h's) on raw row-major arrays, compiled
// for the build machine's SIMD. Free of Eigen: Eigen code built for two instruction sets in one
// program shares template instantiations whose buffer sizes depend on the packet size, and the
// linker keeps only one of each.
#pragma once

#include <cstdint>

#include "core/model/dense_product.h"

namespace sg::decoder_kernels {

// out[r] = max(out[r] + bias, 0) (the hidden layer), or out[r] + bias without `relu`.
template <typename S>
void AddBias(int rows, int width, const S* bias, bool relu, S* out, int64_t ldo);

// out[r] = 0 where active[r] <= 0 (the ReLU's backward, given its output), and sums += the
// columns of the result, rows in order.
template <typename S>
void KeepActiveAndSum(int rows, int width, const S* active, int64_t lda, S* out, int64_t ldo,
                      S* sums);

// sums += the columns of in, rows in order.
template <typename S>
void AddColumnSums(int rows, int width, const S* in, int64_t ldi, S* sums);

}  // namespace sg::decoder_kernels
