// Forward-mode dual numbers for exact derivatives in the rasterizer's tests: a value `a` and N
// partial derivatives `v` (ceres::Jet's member names), with the operations the reference renderer
// and the spherical-harmonics reference use. The value part is computed with exactly the double
// operations of the same expression on the values (a quotient is a / b, not a * (1 / b)), so code
// may decide on the values in double and get the same answers. (The rasterizer's tests link only
// sg_rasterizer; ceres::Jet would need Eigen.)
#pragma once

#include <array>
#include <cmath>

namespace sg::raster::testing {

template <int N>
struct Dual {
  double a = 0;
  std::array<double, N> v{};

  Dual() = default;
  explicit Dual(double value) : a(value) {}
  Dual(double value, int k) : a(value) { v[k] = 1; }  // the k-th variable

  Dual& operator+=(const Dual& o) { return *this = *this + o; }
  Dual& operator-=(const Dual& o) { return *this = *this - o; }
  Dual& operator*=(const Dual& o) { return *this = *this * o; }

  friend Dual operator-(const Dual& x) {
    Dual r(-x.a);
    for (int k = 0; k < N; ++k) r.v[k] = -x.v[k];
    return r;
  }
  friend Dual operator+(const Dual& x, const Dual& y) {
    Dual r(x.a + y.a);
    for (int k = 0; k < N; ++k) r.v[k] = x.v[k] + y.v[k];
    return r;
  }
  friend Dual operator-(const Dual& x, const Dual& y) {
    Dual r(x.a - y.a);
    for (int k = 0; k < N; ++k) r.v[k] = x.v[k] - y.v[k];
    return r;
  }
  friend Dual operator*(const Dual& x, const Dual& y) {
    Dual r(x.a * y.a);
    for (int k = 0; k < N; ++k) r.v[k] = x.a * y.v[k] + x.v[k] * y.a;
    return r;
  }
  friend Dual operator/(const Dual& x, const Dual& y) {
    Dual r(x.a / y.a);
    for (int k = 0; k < N; ++k) r.v[k] = (x.v[k] - r.a * y.v[k]) / y.a;
    return r;
  }
  friend Dual exp(const Dual& x) {
    Dual r(std::exp(x.a));
    for (int k = 0; k < N; ++k) r.v[k] = r.a * x.v[k];
    return r;
  }
  friend Dual sqrt(const Dual& x) {
    Dual r(std::sqrt(x.a));
    for (int k = 0; k < N; ++k) r.v[k] = x.v[k] / (2 * r.a);
    return r;
  }
};

}  // namespace sg::raster::testing
