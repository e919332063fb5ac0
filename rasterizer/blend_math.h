// The per-pixel arithmetic shared by the fast rasterizer and its test reference, so both make the
// same decisions at the 3DGS thresholds (alpha >= 1/255, alpha <= 0.99, transmittance >= 1e-4).
#pragma once

#include <algorithm>
#include <cmath>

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

}  // namespace sg::raster
