// The inner loops of the clustering network's chunks (clustering_network.cc) on raw row-major
// arrays, compiled for the build machine's SIMD. Deliberately free of Eigen: Eigen code built for
// two instruction sets in one program shares template instantiations (blocking, packing) whose
// buffer sizes depend on the packet size, and the linker keeps only one of each.
//
// A chunk has k candidate rows per anchor: row r belongs to anchor r / k and candidate superg[r].
#pragma once

#include <cstdint>

#include "core/model/dense_product.h"  // MultiplyAdd

namespace sg {

// out[r] = P[r / k] - Q[superg[r]] (width columns each); with a bias, max(... + bias, 0) instead;
// without one and with `accumulate`, out[r] += ... .
template <typename S>
void CandidateDifferences(int rows, int k, int width, const S* P, int64_t ldp, const S* Q,
                          int64_t ldq, const int* superg, const S* bias, S* out, int64_t ldo,
                          bool accumulate);

// out[r] = max(out[r] + bias, 0).
template <typename S>
void AddBiasRelu(int rows, int width, const S* bias, S* out, int64_t ldo);

// The backward of CandidateDifferences: dP[a] = sum of dZ over anchor a's rows (overwritten) and
// dQ[superg[r]] -= dZ[r], in row order.
template <typename S>
void ScatterDifferences(int rows, int k, int width, const S* dZ, int64_t ldz, S* dP, int64_t ldp,
                        S* dQ, int64_t ldq, const int* superg);

// out[r] = 0 where active[r] <= 0 (the ReLU's backward, given its output).
template <typename S>
void KeepActive(int rows, int width, const S* active, int64_t lda, S* out, int64_t ldo);

}  // namespace sg
