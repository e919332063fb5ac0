#include "rasterizer/spherical_harmonics.h"

#include <tbb/parallel_for.h>

#include <cmath>

namespace sg::raster {
namespace {

// Direction from the camera centre to the mean, and its length.
float Direction(const ShInputs& in, int i, float d[3]) {
  for (int k = 0; k < 3; ++k) d[k] = in.means[3 * i + k] - in.camera_center[k];
  const float n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  const float inv = n > 0 ? 1.0f / n : 0.0f;
  for (int k = 0; k < 3; ++k) d[k] *= inv;
  return n;
}

}  // namespace

void EvaluateSh(const ShInputs& in, float* colors) {
  const int K = ShCoefficients(in.max_degree), active = ShCoefficients(in.degree);
  tbb::parallel_for(tbb::blocked_range<int>(0, in.count, 2048), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      float d[3], b[16];
      Direction(in, i, d);
      ShBasis(in.degree, d[0], d[1], d[2], b);
      const float* sh = in.coefficients + static_cast<size_t>(i) * K * 3;
      for (int c = 0; c < 3; ++c) {
        float sum = 0.5f;
        for (int k = 0; k < active; ++k) sum += b[k] * sh[3 * k + c];
        colors[3 * i + c] = sum > 0 ? sum : 0.0f;
      }
    }
  });
}

void EvaluateShBackward(const ShInputs& in, const float* d_colors, float* d_coefficients,
                        float* d_means) {
  const int K = ShCoefficients(in.max_degree), active = ShCoefficients(in.degree);
  tbb::parallel_for(tbb::blocked_range<int>(0, in.count, 2048), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      float d[3], b[16];
      const float length = Direction(in, i, d);
      ShBasis(in.degree, d[0], d[1], d[2], b);
      const float* sh = in.coefficients + static_cast<size_t>(i) * K * 3;
      float* dsh = d_coefficients + static_cast<size_t>(i) * K * 3;
      float g[3];
      for (int c = 0; c < 3; ++c) {
        float sum = 0.5f;
        for (int k = 0; k < active; ++k) sum += b[k] * sh[3 * k + c];
        g[c] = sum > 0 ? d_colors[3 * i + c] : 0.0f;
        for (int k = 0; k < active; ++k) dsh[3 * k + c] += b[k] * g[c];
      }
      if (in.degree == 0 || length == 0) continue;
      // d colour / d direction through each basis function: the basis is a polynomial, so its
      // derivative is taken by differentiating along each axis with dual numbers (value, slope).
      float d_dir[3] = {0, 0, 0};
      for (int axis = 0; axis < 3; ++axis) {
        struct Dual {
          float v, s;
          Dual operator*(const Dual& o) const { return {v * o.v, v * o.s + s * o.v}; }
          Dual operator+(const Dual& o) const { return {v + o.v, s + o.s}; }
          Dual operator-(const Dual& o) const { return {v - o.v, s - o.s}; }
          explicit Dual(double x = 0) : v(static_cast<float>(x)), s(0) {}
          Dual(float value, float slope) : v(value), s(slope) {}
        };
        const Dual x(d[0], axis == 0 ? 1.0f : 0.0f), y(d[1], axis == 1 ? 1.0f : 0.0f),
            z(d[2], axis == 2 ? 1.0f : 0.0f);
        Dual db[16];
        ShBasis(in.degree, x, y, z, db);
        for (int k = 1; k < active; ++k)
          for (int c = 0; c < 3; ++c) d_dir[axis] += db[k].s * sh[3 * k + c] * g[c];
      }
      // Through the normalisation of the direction.
      const float dot = d_dir[0] * d[0] + d_dir[1] * d[1] + d_dir[2] * d[2];
      for (int k = 0; k < 3; ++k) d_means[3 * i + k] += (d_dir[k] - d[k] * dot) / length;
    }
  });
}

}  // namespace sg::raster
