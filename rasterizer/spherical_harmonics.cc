#include "rasterizer/spherical_harmonics.h"

#include <tbb/parallel_for.h>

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
        for (int k = 0; k < active; ++k) dsh[3 * k + c] += b[k] * g[c];
      }
      if (in.degree == 0 || length == 0) continue;
      // d colour / d direction through each basis function: the basis is a polynomial, so its
      // derivative is taken by differentiating along each axis with dual numbers (value, slope).
      S d_dir[3] = {0, 0, 0};
      for (int axis = 0; axis < 3; ++axis) {
        struct Dual {
          S v, s;
          Dual operator*(const Dual& o) const { return {v * o.v, v * o.s + s * o.v}; }
          Dual operator+(const Dual& o) const { return {v + o.v, s + o.s}; }
          Dual operator-(const Dual& o) const { return {v - o.v, s - o.s}; }
          explicit Dual(double x = 0) : v(static_cast<S>(x)), s(0) {}
          Dual(S value, S slope) : v(value), s(slope) {}
        };
        const Dual x(d[0], axis == 0 ? S(1) : S(0)), y(d[1], axis == 1 ? S(1) : S(0)),
            z(d[2], axis == 2 ? S(1) : S(0));
        Dual db[16];
        ShBasis(in.degree, x, y, z, db);
        for (int k = 1; k < active; ++k)
          for (int c = 0; c < 3; ++c) d_dir[axis] += db[k].s * sh[3 * k + c] * g[c];
      }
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
