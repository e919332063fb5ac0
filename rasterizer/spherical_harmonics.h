// View-dependent colour from spherical harmonics up to degree 3, with the basis and constants of
// 3DGS (sh_utils.py / forward.cu): colour = SH(direction from the camera) + 0.5, clamped at 0.
// Coefficients are stored per Gaussian as K = (max_degree + 1)² rows of 3 (RGB), as 3DGS's
// features tensor (N, K, 3).
#pragma once

#include <type_traits>
#include <utility>

namespace sg::raster {

constexpr int ShCoefficients(int degree) { return (degree + 1) * (degree + 1); }

// A constant in the arithmetic of T: a scalar, a ceres::Jet, or a SIMD vector of floats (whose
// lanes are Gaussians).
template <typename T>
inline T ShConstant(double v) {
  if constexpr (std::is_arithmetic_v<T>) {
    return static_cast<T>(v);
  } else if constexpr (std::is_constructible_v<T, double>) {
    return T(v);
  } else {
    return T{} + static_cast<std::decay_t<decltype(std::declval<T>()[0])>>(v);
  }
}

// Basis values b[k], k < (degree + 1)², at the unit direction (x, y, z).
template <typename T>
void ShBasis(int degree, T x, T y, T z, T* b) {
  const auto num = [](double v) { return ShConstant<T>(v); };
  constexpr double C0 = 0.28209479177387814, C1 = 0.4886025119029199;
  constexpr double C2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                            -1.0925484305920792, 0.5462742152960396};
  constexpr double C3[7] = {-0.5900435899266435, 2.890611442640554,   -0.4570457994644658,
                            0.3731763325901154,  -0.4570457994644658, 1.445305721320277,
                            -0.5900435899266435};
  b[0] = num(C0);
  if (degree < 1) return;
  b[1] = num(-C1) * y;
  b[2] = num(C1) * z;
  b[3] = num(-C1) * x;
  if (degree < 2) return;
  const T xx = x * x, yy = y * y, zz = z * z;
  b[4] = num(C2[0]) * x * y;
  b[5] = num(C2[1]) * y * z;
  b[6] = num(C2[2]) * (num(2) * zz - xx - yy);
  b[7] = num(C2[3]) * x * z;
  b[8] = num(C2[4]) * (xx - yy);
  if (degree < 3) return;
  b[9] = num(C3[0]) * y * (num(3) * xx - yy);
  b[10] = num(C3[1]) * x * y * z;
  b[11] = num(C3[2]) * y * (num(4) * zz - xx - yy);
  b[12] = num(C3[3]) * z * (num(2) * zz - num(3) * xx - num(3) * yy);
  b[13] = num(C3[4]) * x * (num(4) * zz - xx - yy);
  b[14] = num(C3[5]) * z * (xx - yy);
  b[15] = num(C3[6]) * x * (xx - num(3) * yy);
}

// Gradient with respect to the direction (x, y, z), taken as free, of sum_k w[k] b[k] over
// k = 1 .. (degree + 1)² - 1: each basis polynomial differentiated by hand (the constant b[0]
// has none). One pass, so the backward does not re-evaluate the basis per axis.
template <typename T>
void ShBasisGradient(int degree, T x, T y, T z, const T* w, T grad[3]) {
  const auto num = [](double v) { return ShConstant<T>(v); };
  constexpr double C1 = 0.4886025119029199;
  constexpr double C2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                            -1.0925484305920792, 0.5462742152960396};
  constexpr double C3[7] = {-0.5900435899266435, 2.890611442640554,   -0.4570457994644658,
                            0.3731763325901154,  -0.4570457994644658, 1.445305721320277,
                            -0.5900435899266435};
  T gx = num(0), gy = num(0), gz = num(0);
  if (degree >= 1) {
    gy += num(-C1) * w[1];
    gz += num(C1) * w[2];
    gx += num(-C1) * w[3];
  }
  if (degree >= 2) {
    const T a = num(C2[0]) * w[4], b = num(C2[1]) * w[5], c = num(C2[2]) * w[6],
            d = num(C2[3]) * w[7], e = num(C2[4]) * w[8];
    gx += a * y - num(2) * c * x + d * z + num(2) * e * x;
    gy += a * x + b * z - num(2) * c * y - num(2) * e * y;
    gz += b * y + num(4) * c * z + d * x;
  }
  if (degree >= 3) {
    const T xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
    const T a = num(C3[0]) * w[9], b = num(C3[1]) * w[10], c = num(C3[2]) * w[11],
            d = num(C3[3]) * w[12], e = num(C3[4]) * w[13], f = num(C3[5]) * w[14],
            g = num(C3[6]) * w[15];
    // b9 = y (3xx - yy), b10 = xyz, b11 = y (4zz - xx - yy), b12 = z (2zz - 3xx - 3yy),
    // b13 = x (4zz - xx - yy), b14 = z (xx - yy), b15 = x (xx - 3yy), each times its constant.
    gx += a * num(6) * xy + b * yz - c * num(2) * xy - d * num(6) * xz +
          e * (num(4) * zz - num(3) * xx - yy) + f * num(2) * xz + g * num(3) * (xx - yy);
    gy += a * num(3) * (xx - yy) + b * xz + c * (num(4) * zz - xx - num(3) * yy) - d * num(6) * yz -
          e * num(2) * xy - f * num(2) * yz - g * num(6) * xy;
    gz += b * xy + c * num(8) * yz + d * (num(6) * zz - num(3) * xx - num(3) * yy) +
          e * num(8) * xz + f * (xx - yy);
  }
  grad[0] = gx;
  grad[1] = gy;
  grad[2] = gz;
}

template <typename S>
struct BasicShInputs {
  int count = 0;
  int degree = 0;      // active degree, <= max_degree
  int max_degree = 0;  // storage: ShCoefficients(max_degree) x 3 per Gaussian
  const S* coefficients = nullptr;
  const S* means = nullptr;  // N x 3, world
  S camera_center[3] = {0, 0, 0};
};
using ShInputs = BasicShInputs<float>;

// colors: N x 3.
template <typename S>
void EvaluateSh(const BasicShInputs<S>& in, S* colors);
// Writes the gradients of d_colors (N x 3) to d_coefficients (same layout as the coefficients,
// zero beyond the active degree: no need to clear it first) and adds them to d_means (N x 3),
// which usually holds the rasterizer's gradient already. Channels clamped at 0 pass no gradient.
template <typename S>
void EvaluateShBackward(const BasicShInputs<S>& in, const S* d_colors, S* d_coefficients,
                        S* d_means);

}  // namespace sg::raster
