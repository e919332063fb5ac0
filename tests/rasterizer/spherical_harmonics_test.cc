// Spherical harmonics against the 3DGS basis written out here (its constants and its polynomials
// in the unit view direction), independently of rasterizer/spherical_harmonics.h.
#include "rasterizer/spherical_harmonics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "tests/rasterizer/dual.h"

namespace sg::raster {
namespace {

// The constants of 3DGS's SH evaluation.
constexpr double kC0 = 0.28209479177387814;
constexpr double kC1 = 0.4886025119029199;
constexpr double kC2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                           -1.0925484305920792, 0.5462742152960396};
constexpr double kC3[7] = {-0.5900435899266435, 2.890611442640554,   -0.4570457994644658,
                           0.3731763325901154,  -0.4570457994644658, 1.445305721320277,
                           -0.5900435899266435};

// The 16 basis functions of degrees 0-3 at the unit direction (x, y, z), as 3DGS writes them.
template <typename T>
std::array<T, 16> Basis(T x, T y, T z) {
  auto c = [](double v) { return T(v); };
  const T xx = x * x, yy = y * y, zz = z * z;
  return {c(kC0),
          // degree 1
          c(-kC1) * y, c(kC1) * z, c(-kC1) * x,
          // degree 2
          c(kC2[0]) * x * y, c(kC2[1]) * y * z, c(kC2[2]) * (c(2) * zz - xx - yy),
          c(kC2[3]) * x * z, c(kC2[4]) * (xx - yy),
          // degree 3
          c(kC3[0]) * y * (c(3) * xx - yy), c(kC3[1]) * x * y * z,
          c(kC3[2]) * y * (c(4) * zz - xx - yy),
          c(kC3[3]) * z * (c(2) * zz - c(3) * xx - c(3) * yy),
          c(kC3[4]) * x * (c(4) * zz - xx - yy), c(kC3[5]) * z * (xx - yy),
          c(kC3[6]) * x * (xx - c(3) * yy)};
}

// Unit directions where every basis function of degree 1-3 is far from zero somewhere.
std::vector<std::array<double, 3>> Directions() {
  std::vector<std::array<double, 3>> out;
  for (std::array<double, 3> d :
       {std::array<double, 3>{1, 2, 3}, {-0.3, 0.8, -0.5}, {0.6, -0.1, 0.79}, {-0.7, -0.5, 0.2}}) {
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    out.push_back({d[0] / n, d[1] / n, d[2] / n});
  }
  return out;
}

using BasisFunction = std::function<void(int degree, double x, double y, double z, double* b)>;

// The largest deviation of `basis` from Basis over degrees 1-3 and Directions(); a basis that
// writes past its degree's (degree + 1)² entries counts as a deviation of 1.
double MaxBasisError(const BasisFunction& basis) {
  double worst = 0;
  for (int degree = 1; degree <= 3; ++degree)
    for (const auto& d : Directions()) {
      double b[17];
      std::fill_n(b, 17, 7.0);
      basis(degree, d[0], d[1], d[2], b);
      const std::array<double, 16> expected = Basis(d[0], d[1], d[2]);
      const int n = ShCoefficients(degree);
      for (int k = 0; k < n; ++k) worst = std::max(worst, std::abs(b[k] - expected[k]));
      for (int k = n; k < 17; ++k)
        if (b[k] != 7.0) worst = std::max(worst, 1.0);
    }
  return worst;
}

TEST(SphericalHarmonics, BasisOfDegreesOneToThreeIsThe3dgsBasis) {
  EXPECT_LT(MaxBasisError(ShBasis<double>), 1e-15);
}

// Basis as a BasisFunction: its first (degree + 1)² entries.
void ReferenceBasis(int degree, double x, double y, double z, double* b) {
  const std::array<double, 16> all = Basis(x, y, z);
  std::copy_n(all.begin(), ShCoefficients(degree), b);
}

// The check above sees a wrong sign of any one basis function, and two functions swapped.
TEST(SphericalHarmonics, TheBasisCheckSeesAWrongSignOrOrder) {
  EXPECT_EQ(MaxBasisError(ReferenceBasis), 0.0);
  for (int wrong = 1; wrong < 16; ++wrong)
    EXPECT_GT(MaxBasisError([&](int degree, double x, double y, double z, double* b) {
                ReferenceBasis(degree, x, y, z, b);
                if (wrong < ShCoefficients(degree)) b[wrong] = -b[wrong];
              }),
              0.05)
        << "sign of basis function " << wrong;
  EXPECT_GT(MaxBasisError([](int degree, double x, double y, double z, double* b) {
              ReferenceBasis(degree, x, y, z, b);
              if (degree >= 2) std::swap(b[4], b[5]);
            }),
            0.05);
}

// Along the axes the basis reduces to single constants (worked out by hand from the polynomials).
TEST(SphericalHarmonics, BasisAlongTheAxes) {
  struct Axis {
    double x, y, z;
    std::array<double, 16> b;
  };
  const Axis axes[] = {
      {1, 0, 0, {kC0, 0, 0, -kC1, 0, 0, -kC2[2], 0, kC2[4], 0, 0, 0, 0, -kC3[4], 0, kC3[6]}},
      {0, 1, 0, {kC0, -kC1, 0, 0, 0, 0, -kC2[2], 0, -kC2[4], -kC3[0], 0, -kC3[2], 0, 0, 0, 0}},
      {0, 0, 1, {kC0, 0, kC1, 0, 0, 0, 2 * kC2[2], 0, 0, 0, 0, 0, 2 * kC3[3], 0, 0, 0}},
      {0, 0, -1, {kC0, 0, -kC1, 0, 0, 0, 2 * kC2[2], 0, 0, 0, 0, 0, -2 * kC3[3], 0, 0, 0}}};
  for (const Axis& a : axes) {
    double b[16];
    ShBasis(3, a.x, a.y, a.z, b);
    for (int k = 0; k < 16; ++k)
      EXPECT_NEAR(b[k], a.b[k], 1e-15) << "axis " << a.x << " " << a.y << " " << a.z << " k " << k;
  }
}

// EvaluateSh in float and double: 0.5 + sum_k b_k sh_k per channel, clamped at 0, with the view
// direction from the camera centre to the mean.
TEST(SphericalHarmonics, ColoursOfDegreesOneToThreeAreThe3dgsColours) {
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 0.5);
  const std::vector<std::array<double, 3>> directions = Directions();
  const int N = static_cast<int>(directions.size()), K = ShCoefficients(3);
  const double centre[3] = {0.4, -1.2, 2.0}, distance[4] = {1.0, 3.5, 0.2, 12.0};
  std::vector<double> sh(N * K * 3), means(N * 3);
  for (double& v : sh) v = n(rng);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < 3; ++k) means[3 * i + k] = centre[k] + distance[i] * directions[i][k];
  const std::vector<float> sh_f(sh.begin(), sh.end()), means_f(means.begin(), means.end());
  for (int degree = 1; degree <= 3; ++degree) {
    BasicShInputs<double> in{N,         degree,       3,
                             sh.data(), means.data(), {centre[0], centre[1], centre[2]}};
    ShInputs in_f{N,
                  degree,
                  3,
                  sh_f.data(),
                  means_f.data(),
                  {static_cast<float>(centre[0]), static_cast<float>(centre[1]),
                   static_cast<float>(centre[2])}};
    std::vector<double> rgb(N * 3);
    std::vector<float> rgb_f(N * 3);
    EvaluateSh(in, rgb.data());
    EvaluateSh(in_f, rgb_f.data());
    int clamped = 0;
    for (int i = 0; i < N; ++i) {
      const std::array<double, 16> b = Basis(directions[i][0], directions[i][1], directions[i][2]);
      for (int c = 0; c < 3; ++c) {
        double colour = 0.5;
        for (int k = 0; k < ShCoefficients(degree); ++k) colour += b[k] * sh[(i * K + k) * 3 + c];
        clamped += colour < 0;
        colour = std::max(colour, 0.0);
        EXPECT_NEAR(rgb[3 * i + c], colour, 1e-12) << "degree " << degree << " gaussian " << i;
        EXPECT_NEAR(rgb_f[3 * i + c], colour, 2e-6) << "degree " << degree << " gaussian " << i;
      }
    }
    EXPECT_LT(clamped, 3 * N);
  }
}

// The colour of one Gaussian from Basis (the test's own arithmetic).
template <typename T>
void Colour(int degree, const T* sh, const T* mean, const float* centre, T* rgb) {
  using std::sqrt;
  T d[3] = {mean[0] - T(centre[0]), mean[1] - T(centre[1]), mean[2] - T(centre[2])};
  const T n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (T& v : d) v = v / n;
  const std::array<T, 16> b = Basis(d[0], d[1], d[2]);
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

TEST(SphericalHarmonics, ForwardAndBackwardMatchExactDerivatives) {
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
    using Jet = testing::Dual<3 + 48>;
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
