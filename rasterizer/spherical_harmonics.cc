#include "rasterizer/spherical_harmonics.h"

#include <tbb/parallel_for.h>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

namespace sg::raster {
namespace {

// The passes run on batches of Gaussians, one per lane of T: for float, 16 in the lanes of a SIMD
// vector (the per-Gaussian arithmetic is too short to vectorise otherwise, and the coefficient
// rows are transposed in and out of the lanes); for double, one at a time (T = double).
using ShLanes = float __attribute__((vector_size(16 * sizeof(float))));
template <typename S>
using LanesOf = std::conditional_t<std::is_same_v<S, float>, ShLanes, double>;
template <typename T>
constexpr int kLanes = sizeof(T) / (std::is_same_v<T, double> ? sizeof(double) : sizeof(float));

inline double Sqrt(double x) { return std::sqrt(x); }
inline ShLanes Sqrt(ShLanes x) {
#if defined(__AVX512F__)
  __m512 v;
  std::memcpy(&v, &x, sizeof(v));
  v = _mm512_maskz_sqrt_ps(0xffff, v);  // (maskz: GCC 12 warns on the unmasked form)
  std::memcpy(&x, &v, sizeof(v));
#else
  for (int l = 0; l < 16; ++l) x[l] = std::sqrt(x[l]);
#endif
  return x;
}

// Lane l of a batch value (the value itself for T = double).
template <typename T>
inline auto& Lane(T& v, int l) {
  if constexpr (std::is_same_v<T, double>) {
    (void)l;
    return v;
  } else {
    return reinterpret_cast<float*>(&v)[l];
  }
}

// Gaussians [i0, i0 + n) of one batch in lanes (lanes past n repeat Gaussian i0): the unit
// direction from the camera, its length, the basis, and the active coefficients (3 k + c).
template <typename S, typename T = LanesOf<S>>
struct ShBatch {
  T d[3], length, b[16], sh[48];

  ShBatch(const BasicShInputs<S>& in, int i0, int n) {
    const int K = ShCoefficients(in.max_degree), active = 3 * ShCoefficients(in.degree);
    for (int l = 0; l < kLanes<T>; ++l) {
      const size_t i = static_cast<size_t>(i0 + (l < n ? l : 0));
      for (int k = 0; k < 3; ++k) Lane(d[k], l) = in.means[3 * i + k] - in.camera_center[k];
      const S* row = in.coefficients + i * K * 3;
      for (int j = 0; j < active; ++j) Lane(sh[j], l) = row[j];
    }
    length = Sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const T inv = length > 0 ? 1 / length : T{};
    for (T& v : d) v *= inv;
    ShBasis(in.degree, d[0], d[1], d[2], b);
  }
  // 0.5 + SH colour of channel c, before the clamp at 0.
  T Colour(int degree, int c) const {
    T sum = ShConstant<T>(0.5);
    for (int k = 0; k < ShCoefficients(degree); ++k) sum += b[k] * sh[3 * k + c];
    return sum;
  }
};

template <typename S>
void EvaluateShBatch(const BasicShInputs<S>& in, int i0, int n, S* colors) {
  using T = LanesOf<S>;
  const ShBatch<S> batch(in, i0, n);
  for (int c = 0; c < 3; ++c) {
    T sum = batch.Colour(in.degree, c);
    sum = sum > 0 ? sum : T{};
    for (int l = 0; l < n; ++l) colors[3 * static_cast<size_t>(i0 + l) + c] = Lane(sum, l);
  }
}

template <typename S>
void EvaluateShBackwardBatch(const BasicShInputs<S>& in, const S* d_colors, S* d_coefficients,
                             S* d_means, int i0, int n) {
  using T = LanesOf<S>;
  const int K = ShCoefficients(in.max_degree), active = ShCoefficients(in.degree);
  const ShBatch<S> batch(in, i0, n);
  T g[3];
  for (int c = 0; c < 3; ++c) {
    T up{};
    for (int l = 0; l < n; ++l) Lane(up, l) = d_colors[3 * static_cast<size_t>(i0 + l) + c];
    g[c] = batch.Colour(in.degree, c) > 0 ? up : T{};  // channels clamped at 0 pass nothing
  }
  T dsh[48];
  for (int k = 0; k < active; ++k)
    for (int c = 0; c < 3; ++c) dsh[3 * k + c] = batch.b[k] * g[c];
  for (int l = 0; l < n; ++l) {
    S* row = d_coefficients + static_cast<size_t>(i0 + l) * K * 3;
    for (int j = 0; j < 3 * active; ++j) row[j] = Lane(dsh[j], l);
    std::fill(row + 3 * active, row + 3 * K, S(0));
  }
  if (in.degree == 0) return;
  // d colour / d direction: the basis gradient weighted by <coefficients, colour gradient>.
  T w[16], d_dir[3];
  for (int k = 1; k < active; ++k)
    w[k] = batch.sh[3 * k] * g[0] + batch.sh[3 * k + 1] * g[1] + batch.sh[3 * k + 2] * g[2];
  ShBasisGradient(in.degree, batch.d[0], batch.d[1], batch.d[2], w, d_dir);
  // Through the normalisation of the direction (nothing at zero length).
  const T dot = d_dir[0] * batch.d[0] + d_dir[1] * batch.d[1] + d_dir[2] * batch.d[2];
  const T inv = batch.length > 0 ? 1 / batch.length : T{};
  for (int k = 0; k < 3; ++k) {
    T d_mean = (d_dir[k] - batch.d[k] * dot) * inv;
    for (int l = 0; l < n; ++l) d_means[3 * static_cast<size_t>(i0 + l) + k] += Lane(d_mean, l);
  }
}

}  // namespace

template <typename S>
void EvaluateSh(const BasicShInputs<S>& in, S* colors) {
  constexpr int L = kLanes<LanesOf<S>>;
  tbb::parallel_for(tbb::blocked_range<int>(0, in.count, 2048),
                    [&](const tbb::blocked_range<int>& r) {
                      for (int i = r.begin(); i < r.end(); i += L)
                        EvaluateShBatch(in, i, std::min(L, r.end() - i), colors);
                    });
}

template <typename S>
void EvaluateShBackward(const BasicShInputs<S>& in, const S* d_colors, S* d_coefficients,
                        S* d_means) {
  constexpr int L = kLanes<LanesOf<S>>;
  tbb::parallel_for(tbb::blocked_range<int>(0, in.count, 2048),
                    [&](const tbb::blocked_range<int>& r) {
                      for (int i = r.begin(); i < r.end(); i += L)
                        EvaluateShBackwardBatch(in, d_colors, d_coefficients, d_means, i,
                                                std::min(L, r.end() - i));
                    });
}

template void EvaluateSh(const BasicShInputs<float>&, float*);
template void EvaluateSh(const BasicShInputs<double>&, double*);
template void EvaluateShBackward(const BasicShInputs<float>&, const float*, float*, float*);
template void EvaluateShBackward(const BasicShInputs<double>&, const double*, double*, double*);

}  // namespace sg::raster
