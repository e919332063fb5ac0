#include "clustering/network_kernels.h"

#include <algorithm>
#include <type_traits>

namespace sg {
namespace {

// Runs f with the width as a compile-time constant for the usual hidden sizes, so that the row
// loops compile to straight vector code.
template <typename F>
void WithWidth(int width, F&& f) {
  switch (width) {
    case 16:
      return f(std::integral_constant<int, 16>());
    case 32:
      return f(std::integral_constant<int, 32>());
    case 64:
      return f(std::integral_constant<int, 64>());
    default:
      return f(width);
  }
}

}  // namespace

template <typename S>
void CandidateDifferences(int rows, int k, int width, const S* P, int64_t ldp, const S* Q,
                          int64_t ldq, const int* superg, const S* bias, S* out, int64_t ldo,
                          bool accumulate) {
  WithWidth(width, [&](auto w) {
    for (int a = 0, r = 0; r < rows; ++a) {
      const S* __restrict p = P + a * ldp;
      for (int m = 0; m < k; ++m, ++r) {
        const S* __restrict q = Q + superg[r] * ldq;
        S* __restrict o = out + r * ldo;
        if (bias)
          for (int u = 0; u < w; ++u) o[u] = std::max(p[u] - q[u] + bias[u], S(0));
        else if (accumulate)
          for (int u = 0; u < w; ++u) o[u] += p[u] - q[u];
        else
          for (int u = 0; u < w; ++u) o[u] = p[u] - q[u];
      }
    }
  });
}

template <typename S>
void AddBiasRelu(int rows, int width, const S* bias, S* out, int64_t ldo) {
  WithWidth(width, [&](auto w) {
    for (int r = 0; r < rows; ++r) {
      S* __restrict o = out + r * ldo;
      for (int u = 0; u < w; ++u) o[u] = std::max(o[u] + bias[u], S(0));
    }
  });
}

template <typename S>
void ScatterDifferences(int rows, int k, int width, const S* dZ, int64_t ldz, S* dP, int64_t ldp,
                        S* dQ, int64_t ldq, const int* superg) {
  WithWidth(width, [&](auto w) {
    for (int a = 0, r = 0; r < rows; ++a) {
      S* __restrict dp = dP + a * ldp;
      for (int u = 0; u < w; ++u) dp[u] = 0;
      for (int m = 0; m < k; ++m, ++r) {
        const S* __restrict dz = dZ + r * ldz;
        S* __restrict dq = dQ + superg[r] * ldq;
        for (int u = 0; u < w; ++u) {
          dp[u] += dz[u];
          dq[u] -= dz[u];
        }
      }
    }
  });
}

template <typename S>
void KeepActive(int rows, int width, const S* active, int64_t lda, S* out, int64_t ldo) {
  WithWidth(width, [&](auto w) {
    for (int r = 0; r < rows; ++r) {
      const S* __restrict a = active + r * lda;
      S* __restrict o = out + r * ldo;
      for (int u = 0; u < w; ++u) o[u] = a[u] > S(0) ? o[u] : S(0);
    }
  });
}

#define SG_INSTANTIATE(S)                                                                      \
  template void CandidateDifferences(int, int, int, const S*, int64_t, const S*, int64_t,      \
                                     const int*, const S*, S*, int64_t, bool);                 \
  template void AddBiasRelu(int, int, const S*, S*, int64_t);                                  \
  template void ScatterDifferences(int, int, int, const S*, int64_t, S*, int64_t, S*, int64_t, \
                                   const int*);                                                \
  template void KeepActive(int, int, const S*, int64_t, S*, int64_t);
SG_INSTANTIATE(float)
SG_INSTANTIATE(double)
#undef SG_INSTANTIATE

}  // namespace sg
