#include "core/model/decoder_kernels.h"

namespace sg::decoder_kernels {
template <typename S>
void AddBias(int rows, int width, const S* bias, bool relu, S* out, int64_t ldo) {
  for (int r = 0; r < rows; ++r) {
    S* __restrict o = out + r * ldo;
    if (relu)
      for (int u = 0; u < width; ++u) o[u] = o[u] + bias[u] > S(0) ? o[u] + bias[u] : S(0);
    else
      for (int u = 0; u < width; ++u) o[u] += bias[u];
  }
}

template <typename S>
void KeepActiveAndSum(int rows, int width, const S* active, int64_t lda, S* out, int64_t ldo,
                      S* sums) {
  for (int r = 0; r < rows; ++r) {
    const S* __restrict a = active + r * lda;
    S* __restrict o = out + r * ldo;
    for (int u = 0; u < width; ++u) {
      o[u] = a[u] > S(0) ? o[u] : S(0);
      sums[u] += o[u];
    }
  }
}

template <typename S>
void AddColumnSums(int rows, int width, const S* in, int64_t ldi, S* sums) {
  for (int r = 0; r < rows; ++r)
    for (int u = 0; u < width; ++u) sums[u] += in[r * ldi + u];
}

#define SG_INSTANTIATE(S)                                                       \
  template void AddBias(int, int, const S*, bool, S*, int64_t);                 \
  template void KeepActiveAndSum(int, int, const S*, int64_t, S*, int64_t, S*); \
  template void AddColumnSums(int, int, const S*, int64_t, S*);
SG_INSTANTIATE(float)
SG_INSTANTIATE(double)
#undef SG_INSTANTIATE

}  // namespace sg::decoder_kernels
