// View-dependent colour from spherical harmonics up to degree 3, with the basis and constants of
// 3DGS (sh_utils.py / forward.cu): colour = SH(direction from the camera) + 0.5, clamped at 0.
// Coefficients are stored per Gaussian as K = (max_degree + 1)² rows of 3 (RGB), as 3DGS's
// features tensor (N, K, 3).
#pragma once

namespace sg::raster {

constexpr int ShCoefficients(int degree) { return (degree + 1) * (degree + 1); }

// Basis values b[k], k < (degree + 1)², at the unit direction (x, y, z).
template <typename T>
void ShBasis(int degree, T x, T y, T z, T* b) {
  constexpr double C0 = 0.28209479177387814, C1 = 0.4886025119029199;
  constexpr double C2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                            -1.0925484305920792, 0.5462742152960396};
  constexpr double C3[7] = {-0.5900435899266435, 2.890611442640554, -0.4570457994644658,
                            0.3731763325901154, -0.4570457994644658, 1.445305721320277,
                            -0.5900435899266435};
  b[0] = T(C0);
  if (degree < 1) return;
  b[1] = T(-C1) * y;
  b[2] = T(C1) * z;
  b[3] = T(-C1) * x;
  if (degree < 2) return;
  const T xx = x * x, yy = y * y, zz = z * z;
  b[4] = T(C2[0]) * x * y;
  b[5] = T(C2[1]) * y * z;
  b[6] = T(C2[2]) * (T(2) * zz - xx - yy);
  b[7] = T(C2[3]) * x * z;
  b[8] = T(C2[4]) * (xx - yy);
  if (degree < 3) return;
  b[9] = T(C3[0]) * y * (T(3) * xx - yy);
  b[10] = T(C3[1]) * x * y * z;
  b[11] = T(C3[2]) * y * (T(4) * zz - xx - yy);
  b[12] = T(C3[3]) * z * (T(2) * zz - T(3) * xx - T(3) * yy);
  b[13] = T(C3[4]) * x * (T(4) * zz - xx - yy);
  b[14] = T(C3[5]) * z * (xx - yy);
  b[15] = T(C3[6]) * x * (xx - T(3) * yy);
}

// Gradient with respect to the direction (x, y, z), taken as free, of sum_k w[k] b[k] over
// k = 1 .. (degree + 1)² - 1: each basis polynomial differentiated by hand (the constant b[0]
// has none). One pass, so the backward does not re-evaluate the basis per axis.
template <typename T>
void ShBasisGradient(int degree, T x, T y, T z, const T* w, T grad[3]) {
  constexpr double C1 = 0.4886025119029199;
  constexpr double C2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                            -1.0925484305920792, 0.5462742152960396};
  constexpr double C3[7] = {-0.5900435899266435, 2.890611442640554, -0.4570457994644658,
                            0.3731763325901154, -0.4570457994644658, 1.445305721320277,
                            -0.5900435899266435};
  T gx(0), gy(0), gz(0);
  if (degree >= 1) {
    gy += T(-C1) * w[1];
    gz += T(C1) * w[2];
    gx += T(-C1) * w[3];
  }
  if (degree >= 2) {
    const T a = T(C2[0]) * w[4], b = T(C2[1]) * w[5], c = T(C2[2]) * w[6], d = T(C2[3]) * w[7],
            e = T(C2[4]) * w[8];
    gx += a * y - T(2) * c * x + d * z + T(2) * e * x;
    gy += a * x + b * z - T(2) * c * y - T(2) * e * y;
    gz += b * y + T(4) * c * z + d * x;
  }
  if (degree >= 3) {
    const T xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
    const T a = T(C3[0]) * w[9], b = T(C3[1]) * w[10], c = T(C3[2]) * w[11], d = T(C3[3]) * w[12],
            e = T(C3[4]) * w[13], f = T(C3[5]) * w[14], g = T(C3[6]) * w[15];
    // b9 = y (3xx - yy), b10 = xyz, b11 = y (4zz - xx - yy), b12 = z (2zz - 3xx - 3yy),
    // b13 = x (4zz - xx - yy), b14 = z (xx - yy), b15 = x (xx - 3yy), each times its constant.
    gx += a * T(6) * xy + b * yz - c * T(2) * xy - d * T(6) * xz + e * (T(4) * zz - T(3) * xx - yy) +
          f * T(2) * xz + g * T(3) * (xx - yy);
    gy += a * T(3) * (xx - yy) + b * xz + c * (T(4) * zz - xx - T(3) * yy) - d * T(6) * yz -
          e * T(2) * xy - f * T(2) * yz - g * T(6) * xy;
    gz += b * xy + c * T(8) * yz + d * (T(6) * zz - T(3) * xx - T(3) * yy) + e * T(8) * xz +
          f * (xx - yy);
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
