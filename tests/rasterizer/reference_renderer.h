// The slow, obviously correct renderer the fast rasterizer is tested against: per pixel, every
// Gaussian sorted by depth, no tiles and no culling beyond the 3DGS rules. Templated on the
// scalar so that dual numbers (tests/rasterizer/dual.h) give exact derivatives of the same
// arithmetic.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "rasterizer/blend_math.h"
#include "rasterizer/rasterizer.h"

namespace sg::raster::testing {

template <typename S>
struct RefGaussian {
  S mean[3], log_scale[3], rotation[4], opacity_logit;
  std::vector<S> values;
};

template <typename S>
struct RefProjection {
  bool visible = false;
  S u{}, v{}, A{}, B{}, C{}, opacity{}, depth{};
};

inline double Value(double x) { return x; }
template <typename J>
double Value(const J& x) {
  return x.a;
}

template <typename S>
RefProjection<S> RefProject(const RasterCamera& cam, const RefGaussian<S>& g) {
  using std::exp;
  using std::sqrt;
  RefProjection<S> p;
  S pc[3];
  for (int r = 0; r < 3; ++r)
    pc[r] = S(cam.R[3 * r]) * g.mean[0] + S(cam.R[3 * r + 1]) * g.mean[1] +
            S(cam.R[3 * r + 2]) * g.mean[2] + S(cam.t[r]);
  const S z = pc[2];
  if (!(Value(z) > cam.near_plane)) return p;
  const S n = sqrt(g.rotation[0] * g.rotation[0] + g.rotation[1] * g.rotation[1] +
                   g.rotation[2] * g.rotation[2] + g.rotation[3] * g.rotation[3]);
  const S r = g.rotation[0] / n, x = g.rotation[1] / n, y = g.rotation[2] / n,
          w = g.rotation[3] / n;
  const S R[3][3] = {
      {S(1) - S(2) * (y * y + w * w), S(2) * (x * y - r * w), S(2) * (x * w + r * y)},
      {S(2) * (x * y + r * w), S(1) - S(2) * (x * x + w * w), S(2) * (y * w - r * x)},
      {S(2) * (x * w - r * y), S(2) * (y * w + r * x), S(1) - S(2) * (x * x + y * y)}};
  S M[3][3], Sigma[3][3];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) M[a][b] = R[a][b] * exp(g.log_scale[b]);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      Sigma[a][b] = M[a][0] * M[b][0] + M[a][1] * M[b][1] + M[a][2] * M[b][2];
  const double lim_x = kFrustumSlack * 0.5 * cam.width / cam.fx;
  const double lim_y = kFrustumSlack * 0.5 * cam.height / cam.fy;
  S tx = pc[0], ty = pc[1];
  if (Value(pc[0] / z) > lim_x) tx = S(lim_x) * z;
  if (Value(pc[0] / z) < -lim_x) tx = S(-lim_x) * z;
  if (Value(pc[1] / z) > lim_y) ty = S(lim_y) * z;
  if (Value(pc[1] / z) < -lim_y) ty = S(-lim_y) * z;
  const S J[2][3] = {{S(cam.fx) / z, S(0), -S(cam.fx) * tx / (z * z)},
                     {S(0), S(cam.fy) / z, -S(cam.fy) * ty / (z * z)}};
  S T[2][3];
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 3; ++b)
      T[a][b] = J[a][0] * S(cam.R[b]) + J[a][1] * S(cam.R[3 + b]) + J[a][2] * S(cam.R[6 + b]);
  S cov[2][2];
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) {
      S sum(0);
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) sum += T[a][k] * Sigma[k][l] * T[b][l];
      cov[a][b] = sum;
    }
  const S ca = cov[0][0] + S(kLowPass), cb = cov[0][1], cc = cov[1][1] + S(kLowPass);
  const S det = ca * cc - cb * cb;
  if (!(Value(det) > 0)) return p;
  p.opacity = S(1) / (S(1) + exp(-g.opacity_logit));
  if (!(Value(p.opacity) >= kMinAlpha)) return p;
  p.visible = true;
  p.u = S(cam.fx) * pc[0] / z + S(cam.cx);
  p.v = S(cam.fy) * pc[1] / z + S(cam.cy);
  p.A = cc / det;
  p.B = -cb / det;
  p.C = ca / det;
  p.depth = z;
  return p;
}

// Renders channels x H x W, alpha and depth (alpha-blended camera z).
template <typename S>
void RefRender(const RasterCamera& cam, const std::vector<RefGaussian<S>>& gs, int channels,
               const float* background, std::vector<S>* image, std::vector<S>* alpha,
               std::vector<S>* depth) {
  using std::exp;
  const int W = cam.width, H = cam.height;
  std::vector<RefProjection<S>> proj;
  for (const auto& g : gs) proj.push_back(RefProject(cam, g));
  std::vector<int> order(gs.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return static_cast<float>(Value(proj[a].depth)) < static_cast<float>(Value(proj[b].depth));
  });
  // The visible Gaussians in depth order with their projections' values, so that the pairs far
  // outside a footprint are skipped in double: Value() of the S arithmetic below is the same double
  // arithmetic on these values, and below min_power alpha = opacity e^power is under 1/255 even
  // with a margin for the rounding of log and exp. Derivatives are then only carried through the
  // pairs near a footprint.
  struct Values {
    int index;
    double u, v, A, B, C, min_power;
  };
  std::vector<Values> visible;
  for (int i : order) {
    const RefProjection<S>& p = proj[i];
    if (!p.visible) continue;
    visible.push_back({i, Value(p.u), Value(p.v), Value(p.A), Value(p.B), Value(p.C),
                       std::log(kMinAlpha / Value(p.opacity)) - 1e-3});
  }
  image->assign(static_cast<size_t>(channels) * W * H, S(0));
  alpha->assign(static_cast<size_t>(W) * H, S(0));
  depth->assign(static_cast<size_t>(W) * H, S(0));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      S Tr(1);
      std::vector<S> color(channels, S(0));
      S d(0);
      for (const Values& q : visible) {
        const double power_value = Power(q.A, q.B, q.C, (x + 0.5) - q.u, (y + 0.5) - q.v);
        if (power_value > 0 || power_value < q.min_power) continue;
        const int i = q.index;
        const RefProjection<S>& p = proj[i];
        const S power = Power(p.A, p.B, p.C, S(x + 0.5) - p.u, S(y + 0.5) - p.v);
        if (Value(power) > 0) continue;
        S a = p.opacity * exp(power);
        if (Value(a) > kMaxAlpha) a = S(kMaxAlpha);
        if (Value(a) < kMinAlpha) continue;
        const S next = Tr * (S(1) - a);
        if (Value(next) < kMinTransmittance) break;
        for (int c = 0; c < channels; ++c) color[c] += gs[i].values[c] * a * Tr;
        d += p.depth * a * Tr;
        Tr = next;
      }
      const size_t pixel = static_cast<size_t>(y) * W + x;
      for (int c = 0; c < channels; ++c)
        (*image)[static_cast<size_t>(c) * W * H + pixel] =
            color[c] + Tr * S(background ? background[c] : 0.0f);
      (*alpha)[pixel] = S(1) - Tr;
      (*depth)[pixel] = d;
    }
}

}  // namespace sg::raster::testing
