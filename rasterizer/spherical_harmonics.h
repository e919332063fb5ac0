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
// Adds the gradients of d_colors (N x 3) to d_coefficients (same layout as the coefficients;
// only the active degree's rows are touched) and d_means (N x 3). Channels clamped at 0 pass no
// gradient.
template <typename S>
void EvaluateShBackward(const BasicShInputs<S>& in, const S* d_colors, S* d_coefficients,
                        S* d_means);

}  // namespace sg::raster
