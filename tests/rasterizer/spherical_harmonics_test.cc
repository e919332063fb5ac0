#include "rasterizer/spherical_harmonics.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace sg::raster {
namespace {

// The colour of one Gaussian, written out directly (the test's own arithmetic).
template <typename T>
void Colour(int degree, const T* sh, const T* mean, const float* centre, T* rgb) {
  using std::sqrt;
  T d[3] = {mean[0] - T(centre[0]), mean[1] - T(centre[1]), mean[2] - T(centre[2])};
  const T n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (T& v : d) v = v / n;
  T b[16];
  ShBasis(degree, d[0], d[1], d[2], b);
  for (int c = 0; c < 3; ++c) {
    T sum(0.5);
    for (int k = 0; k < ShCoefficients(degree); ++k) sum += b[k] * sh[3 * k + c];
    rgb[c] = sum;  // the clamp at 0 is checked separately
  }
}

TEST(SphericalHarmonics, DegreeZeroIsTheDcTerm) {
  const float sh[3] = {1.0f, -1.0f, 0.0f}, mean[3] = {1, 2, 3};
  ShInputs in{1, 0, 0, sh, mean, {0, 0, 0}};
  float rgb[3];
  EvaluateSh(in, rgb);
  EXPECT_FLOAT_EQ(rgb[0], 0.5f + 0.28209479177387814f);
  EXPECT_FLOAT_EQ(rgb[1], std::max(0.0f, 0.5f - 0.28209479177387814f));
  EXPECT_FLOAT_EQ(rgb[2], 0.5f);
}

TEST(SphericalHarmonics, ForwardAndBackwardMatchJetDerivatives) {
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0, 0.4f);
  const int N = 30, max_degree = 3, K = ShCoefficients(max_degree);
  std::vector<float> sh(N * K * 3), means(N * 3), up(N * 3);
  for (float& v : sh) v = n(rng);
  for (float& v : means) v = 3 * n(rng);
  for (float& v : up) v = n(rng);
  for (int degree = 0; degree <= 3; ++degree) {
    ShInputs in{N, degree, max_degree, sh.data(), means.data(), {0.3f, -0.2f, 0.1f}};
    // d_sh starts as garbage: the backward writes it; d_means starts at 0 as it is added to.
    std::vector<float> rgb(N * 3), d_sh(N * K * 3, 7.0f), d_means(N * 3, 0);
    EvaluateSh(in, rgb.data());
    EvaluateShBackward(in, up.data(), d_sh.data(), d_means.data());
    using Jet = ceres::Jet<double, 3 + 48>;
    for (int i = 0; i < N; ++i) {
      Jet m[3], coeffs[48], out[3];
      for (int k = 0; k < 3; ++k) m[k] = Jet(means[3 * i + k], k);
      for (int k = 0; k < 48; ++k) coeffs[k] = Jet(sh[i * K * 3 + k], 3 + k);
      Colour(degree, coeffs, m, in.camera_center, out);
      for (int c = 0; c < 3; ++c) {
        const bool clamped = out[c].a < 0;
        EXPECT_NEAR(rgb[3 * i + c], clamped ? 0.0 : out[c].a, 1e-5);
        if (clamped) continue;
        // Accumulate the expected gradient of <up, rgb>.
        for (int k = 0; k < 3; ++k) out[c].v[k] *= up[3 * i + c];
      }
      for (int k = 0; k < 3; ++k) {
        double expected = 0;
        for (int c = 0; c < 3; ++c)
          if (out[c].a >= 0) expected += out[c].v[k];
        EXPECT_NEAR(d_means[3 * i + k], expected, 1e-4 * std::max(1.0, std::abs(expected)))
            << "degree " << degree << " gaussian " << i;
      }
      for (int k = 0; k < 48; ++k) {
        const int c = k % 3;
        const double expected = out[c].a >= 0 ? out[c].v[3 + k] * up[3 * i + c] : 0.0;
        EXPECT_NEAR(d_sh[i * K * 3 + k], expected, 1e-5)
            << "degree " << degree << " coefficient " << k;
      }
    }
  }
}

}  // namespace
}  // namespace sg::raster
