#include "core/model/dense_product.h"

namespace sg {
namespace {

// A block of kRows x width of C (width <= kWidth), its accumulators in registers when width is
// kWidth: a row of B is loaded once for kRows rows of A.
template <typename S, int kRows, int kWidth, bool kFull>
inline void Block(int width, int depth, const S* a, int64_t a_row, int64_t a_depth, const S* b,
                  int64_t ldb, S* c, int64_t ldc, bool accumulate) {
  const int w = kFull ? kWidth : width;
  S acc[kRows][kWidth];
  for (int r = 0; r < kRows; ++r)
    for (int n = 0; n < kWidth; ++n) acc[r][n] = accumulate && n < w ? c[r * ldc + n] : S(0);
  for (int d = 0; d < depth; ++d) {
    const S* bd = b + d * ldb;
    for (int r = 0; r < kRows; ++r) {
      const S ar = a[r * a_row + d * a_depth];
      if (kFull) {
        for (int n = 0; n < kWidth; ++n) acc[r][n] += ar * bd[n];
      } else {
        for (int n = 0; n < w; ++n) acc[r][n] += ar * bd[n];
      }
    }
  }
  for (int r = 0; r < kRows; ++r)
    for (int n = 0; n < w; ++n) c[r * ldc + n] = acc[r][n];
}

template <typename S, int kRows, int kWidth>
void Rows(int rows_begin, int rows, int cols, int depth, const S* a, int64_t a_row, int64_t a_depth,
          const S* b, int64_t ldb, S* c, int64_t ldc, bool accumulate, int* done) {
  int r = rows_begin;
  for (; r + kRows <= rows; r += kRows) {
    int n = 0;
    for (; n + kWidth <= cols; n += kWidth)
      Block<S, kRows, kWidth, true>(kWidth, depth, a + r * a_row, a_row, a_depth, b + n, ldb,
                                    c + r * ldc + n, ldc, accumulate);
    // The decoders' widths (k, 3k, 7k, inputs of 35 or 36) leave narrow remainders: half-width
    // blocks keep them in registers.
    constexpr int kHalf = kWidth / 2;
    for (; n + kHalf <= cols; n += kHalf)
      Block<S, kRows, kHalf, true>(kHalf, depth, a + r * a_row, a_row, a_depth, b + n, ldb,
                                   c + r * ldc + n, ldc, accumulate);
    if (n < cols)
      Block<S, kRows, kHalf, false>(cols - n, depth, a + r * a_row, a_row, a_depth, b + n, ldb,
                                    c + r * ldc + n, ldc, accumulate);
  }
  *done = r;
}

}  // namespace

template <typename S>
void MultiplyAdd(int rows, int cols, int depth, const S* a, int64_t a_row, int64_t a_depth,
                 const S* b, int64_t ldb, S* c, int64_t ldc, bool accumulate) {
  // Blocks of 8 rows by two 512-bit registers: 16 accumulators, and each row of B serves 8 rows.
  constexpr int kWidth = 128 / sizeof(S);
  int done = 0;
  Rows<S, 8, kWidth>(0, rows, cols, depth, a, a_row, a_depth, b, ldb, c, ldc, accumulate, &done);
  Rows<S, 4, kWidth>(done, rows, cols, depth, a, a_row, a_depth, b, ldb, c, ldc, accumulate, &done);
  Rows<S, 1, kWidth>(done, rows, cols, depth, a, a_row, a_depth, b, ldb, c, ldc, accumulate, &done);
}

#define SG_INSTANTIATE(S)                                                                     \
  template void MultiplyAdd(int, int, int, const S*, int64_t, int64_t, const S*, int64_t, S*, \
                            int64_t, bool);
SG_INSTANTIATE(float)
SG_INSTANTIATE(double)
#undef SG_INSTANTIATE

}  // namespace sg
