#include "rasterizer/spherical_harmonics.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace sg::raster {
namespace {

// Direction from the camera centre to the mean, and its length.
template <typename S>
S Direction(const BasicShInputs<S>& in, int i, S d[3]) {
  for (int k = 0; k < 3; ++k) d[k] = in.means[3 * i + k] - in.camera_center[k];
  const S n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  const S inv = n > 0 ? S(1) / n : S(0);
  for (int k = 0; k < 3; ++k) d[k] *= inv;
  return n;
}

}  // namespace

template <typename S>
void EvaluateSh(const BasicShInputs<S>& in, S* colors) {
  const int K = ShCoefficients(in.max_degree), active = ShCoefficients(in.degree);
  tbb::parallel_for(tbb::blocked_range<int>(0, in.count, 2048), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      S d[3], b[16];
      Direction(in, i, d);
      ShBasis(in.degree, d[0], d[1], d[2], b);
      const S* sh = in.coefficients + static_cast<size_t>(i) * K * 3;
      for (int c = 0; c < 3; ++c) {
        S sum = 0.5f;
        for (int k = 0; k < active; ++k) sum += b[k] * sh[3 * k + c];
        colors[3 * i + c] = sum > 0 ? sum : S(0);
      }
    }
  });
}

template <typename S>
void EvaluateShBackward(const BasicShInputs<S>& in, const S* d_colors, S* d_coefficients,
                        S* d_means) {
  const int K = ShCoefficients(in.max_degree), active = ShCoefficients(in.degree);
  tbb::parallel_for(tbb::blocked_range<int>(0, in.count, 2048), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      S d[3], b[16];
      const S length = Direction(in, i, d);
      ShBasis(in.degree, d[0], d[1], d[2], b);
      const S* sh = in.coefficients + static_cast<size_t>(i) * K * 3;
      S* dsh = d_coefficients + static_cast<size_t>(i) * K * 3;
      S g[3];
      for (int c = 0; c < 3; ++c) {
        S sum = 0.5f;
        for (int k = 0; k < active; ++k) sum += b[k] * sh[3 * k + c];
        g[c] = sum > 0 ? d_colors[3 * i + c] : S(0);
        for (int k = 0; k < active; ++k) dsh[3 * k + c] = b[k] * g[c];
      }
      std::fill(dsh + 3 * active, dsh + 3 * K, S(0));
      if (in.degree == 0 || length == 0) continue;
      // d colour / d direction: the basis gradient weighted by <coefficients, colour gradient>.
      S w[16], d_dir[3];
      for (int k = 1; k < active; ++k) w[k] = sh[3 * k] * g[0] + sh[3 * k + 1] * g[1] + sh[3 * k + 2] * g[2];
      ShBasisGradient(in.degree, d[0], d[1], d[2], w, d_dir);
      // Through the normalisation of the direction.
      const S dot = d_dir[0] * d[0] + d_dir[1] * d[1] + d_dir[2] * d[2];
      for (int k = 0; k < 3; ++k) d_means[3 * i + k] += (d_dir[k] - d[k] * dot) / length;
    }
  });
}

template void EvaluateSh(const BasicShInputs<float>&, float*);
template void EvaluateSh(const BasicShInputs<double>&, double*);
template void EvaluateShBackward(const BasicShInputs<float>&, const float*, float*, float*);
template void EvaluateShBackward(const BasicShInputs<double>&, const double*, double*, double*);

}  // namespace sg::raster
