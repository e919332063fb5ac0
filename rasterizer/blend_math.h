// The per-pixel arithmetic shared by the fast rasterizer and its test reference, so both make the
// same decisions at the 3DGS thresholds (alpha >= 1/255, alpha <= 0.99, transmittance >= 1e-4).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace sg::raster {

constexpr float kMinAlpha = 1.0f / 255.0f;  // 3DGS: contributions below are skipped
constexpr float kMaxAlpha = 0.99f;          // 3DGS: alpha clamp
constexpr float kMinTransmittance = 1e-4f;  // 3DGS: a pixel stops once T would fall below
constexpr float kLowPass = 0.3f;            // 3DGS: added to the 2D covariance diagonal (pixels²)
constexpr float kFrustumSlack = 1.3f;       // 3DGS: Jacobian clamp at 1.3 tan(fov / 2)

// Gaussian falloff exponent at offset (dx, dy) from the projected mean, conic = inverse 2D
// covariance [A B; B C].
template <typename T>
inline T Power(T A, T B, T C, T dx, T dy) {
  return T(-0.5) * (A * dx * dx + C * dy * dy) - B * dx * dy;
}

// Value selects (not std::min/max, which return references): these become SIMD min/max.
template <typename S>
inline S MinOf(S a, S b) {
  return a < b ? a : b;
}
template <typename S>
inline S MaxOf(S a, S b) {
  return a > b ? a : b;
}

// exp(x) within 4 ulp for x <= 0, written so that loops over pixels vectorise: Cody-Waite
// range reduction to x = n ln2 + r with |r| <= ln2 / 2, a degree-5 near-minimax polynomial for
// e^r (Chebyshev fit, absolute error 8e-8) and 2^n applied exactly.
// One definition for a float and for SIMD lanes (`times_pow2(e, n)` returns e 2^n for an integral
// float n in [-126, 0]: exact, so every implementation gives the same bits), so the SIMD loops and
// the scalar ones compute the same bits.
template <typename F, typename TimesPow2>
inline F FastExpOf(F x, TimesPow2 times_pow2) {
  const F lo = F{} - 87.0f, zero = F{};
  x = x > lo ? x : lo;
  x = x < zero ? x : zero;  // callers only need x <= 0; larger values are rejected before use
  // Round x / ln2 to the nearest integer with the float magic-number trick (no rounding call).
  const F magic = F{} + 12582912.0f;
  const F n = (x * 1.44269504088896341f + magic) - magic;
  const F r = (x - n * 0.693359375f) + n * 2.12194440e-4f;
  F p = F{} + 8.369148490856347e-3f;
  p = p * r + 4.191750724961526e-2f;
  p = p * r + 1.6666505260408124e-1f;
  p = p * r + 4.9998869378303396e-1f;
  p = p * r + 1.00000001077157f;
  p = p * r + 1.0000000754548972f;
  return times_pow2(p, n);
}
// e 2^n through the exponent bits; `to_int` truncates to the matching integer type.
template <typename F, typename ToInt>
inline F TimesPow2ByBits(F e, F n, ToInt to_int) {
  const auto bits = (to_int(n) + 127) << 23;
  F scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return e * scale;
}
inline float FastExp(float x) {
  return FastExpOf(x, [](float e, float n) {
    return TimesPow2ByBits(e, n, [](float v) { return static_cast<int32_t>(v); });
  });
}

// The exponential of the blend: the polynomial in float, the library's in double (the gradient
// check path).
inline float BlendExp(float x) { return FastExp(x); }
inline double BlendExp(double x) { return std::exp(x < 0 ? x : 0.0); }

}  // namespace sg::raster
