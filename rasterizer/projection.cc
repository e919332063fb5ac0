#include "rasterizer/projection.h"

#include <algorithm>
#include <cmath>

#include "rasterizer/blend_math.h"

namespace sg::raster {
namespace {

// Per-Gaussian work is O(N), not the hot path: it runs in double so that nearly degenerate
// covariances keep their precision; results are stored as float.
struct Mat3 {
  double m[3][3];
};

struct Geometry {
  double pc[3];       // camera-space mean
  double qn[4];       // normalised quaternion (w, x, y, z)
  double q_norm;      // |raw quaternion|
  double Rq[3][3];    // rotation of the Gaussian
  double s[3];        // scales
  double M[3][3];     // Rq diag(s)
  double Sigma[3][3];
  double tx, ty;      // clamped x, y used in the Jacobian (3DGS)
  bool clamped_x, clamped_y;
  double J[2][3];
  double Tm[2][3];    // J Rc
  double a, b, c;     // 2D covariance with the low-pass
  double det;
};

void RotationFromQuaternion(const double q[4], double R[3][3]) {
  const double r = q[0], x = q[1], y = q[2], z = q[3];
  R[0][0] = 1 - 2 * (y * y + z * z);
  R[0][1] = 2 * (x * y - r * z);
  R[0][2] = 2 * (x * z + r * y);
  R[1][0] = 2 * (x * y + r * z);
  R[1][1] = 1 - 2 * (x * x + z * z);
  R[1][2] = 2 * (y * z - r * x);
  R[2][0] = 2 * (x * z - r * y);
  R[2][1] = 2 * (y * z + r * x);
  R[2][2] = 1 - 2 * (x * x + y * y);
}

// False when the Gaussian is behind the near plane or its inputs are not finite.
template <typename S>
bool ComputeGeometry(const RasterCamera& cam, const BasicGaussianInputs<S>& gs, int i, Geometry* g) {
  const S* mean = gs.means + 3 * static_cast<size_t>(i);
  for (int r = 0; r < 3; ++r)
    g->pc[r] = cam.R[3 * r] * double(mean[0]) + cam.R[3 * r + 1] * double(mean[1]) +
               cam.R[3 * r + 2] * double(mean[2]) + cam.t[r];
  const double z = g->pc[2];
  if (!(z > cam.near_plane) || !std::isfinite(g->pc[0]) || !std::isfinite(g->pc[1])) return false;

  const S* q = gs.rotations + 4 * static_cast<size_t>(i);
  g->q_norm = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] +
                        double(q[3]) * q[3]);
  if (!(g->q_norm > 0) || !std::isfinite(g->q_norm)) return false;
  for (int k = 0; k < 4; ++k) g->qn[k] = q[k] / g->q_norm;
  RotationFromQuaternion(g->qn, g->Rq);
  const S* ls = gs.log_scales + 3 * static_cast<size_t>(i);
  for (int k = 0; k < 3; ++k) g->s[k] = std::exp(double(ls[k]));
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) g->M[r][k] = g->Rq[r][k] * g->s[k];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      g->Sigma[r][k] = g->M[r][0] * g->M[k][0] + g->M[r][1] * g->M[k][1] + g->M[r][2] * g->M[k][2];

  // Jacobian of the perspective projection, with x/z and y/z clamped to 1.3 tan(fov / 2).
  const double lim_x = kFrustumSlack * 0.5 * cam.width / cam.fx;
  const double lim_y = kFrustumSlack * 0.5 * cam.height / cam.fy;
  const double xz = g->pc[0] / z, yz = g->pc[1] / z;
  g->clamped_x = xz < -lim_x || xz > lim_x;
  g->clamped_y = yz < -lim_y || yz > lim_y;
  g->tx = std::clamp(xz, -lim_x, lim_x) * z;
  g->ty = std::clamp(yz, -lim_y, lim_y) * z;
  g->J[0][0] = cam.fx / z;
  g->J[0][1] = 0;
  g->J[0][2] = -cam.fx * g->tx / (z * z);
  g->J[1][0] = 0;
  g->J[1][1] = cam.fy / z;
  g->J[1][2] = -cam.fy * g->ty / (z * z);
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 3; ++k)
      g->Tm[r][k] = g->J[r][0] * cam.R[k] + g->J[r][1] * cam.R[3 + k] + g->J[r][2] * cam.R[6 + k];
  double cov[2][2];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k) {
      double sum = 0;
      for (int p = 0; p < 3; ++p)
        for (int n = 0; n < 3; ++n) sum += g->Tm[r][p] * g->Sigma[p][n] * g->Tm[k][n];
      cov[r][k] = sum;
    }
  g->a = cov[0][0] + kLowPass;
  g->b = 0.5 * (cov[0][1] + cov[1][0]);
  g->c = cov[1][1] + kLowPass;
  g->det = g->a * g->c - g->b * g->b;
  return std::isfinite(g->det);
}

}  // namespace

template <typename S>
Projection<S> Project(const RasterCamera& cam, const BasicGaussianInputs<S>& gs, int i) {
  Projection<S> p;
  Geometry g;
  if (!ComputeGeometry(cam, gs, i, &g) || !(g.det > 0)) return p;
  const double logit = gs.opacity_logits[i];
  const double opacity = 1.0 / (1.0 + std::exp(-logit));
  p.opacity = static_cast<S>(opacity);
  if (!(p.opacity >= kMinAlpha)) return p;  // alpha = opacity * G <= opacity never reaches 1/255
  const double z = g.pc[2];
  p.u = static_cast<S>(cam.fx * g.pc[0] / z + cam.cx);
  p.v = static_cast<S>(cam.fy * g.pc[1] / z + cam.cy);
  p.depth = static_cast<S>(z);
  p.conic[0] = static_cast<S>(g.c / g.det);
  p.conic[1] = static_cast<S>(-g.b / g.det);
  p.conic[2] = static_cast<S>(g.a / g.det);
  // alpha >= 1/255 needs power >= -ln(255 opacity): a Mahalanobis radius² of 2 ln(255 opacity),
  // widened a little so float rounding never drops a pixel the blend would keep.
  const double extent2 = 2.0 * std::log(opacity / kMinAlpha) * (1 + 1e-3) + 1e-3;
  p.extent2 = static_cast<S>(extent2);
  p.half_width = static_cast<S>(std::sqrt(extent2 * g.a) + 1e-3);
  p.half_height = static_cast<S>(std::sqrt(extent2 * g.c) + 1e-3);
  p.visible = std::isfinite(p.u) && std::isfinite(p.v) && std::isfinite(p.half_width) &&
              std::isfinite(p.half_height) && std::isfinite(p.conic[0]) &&
              std::isfinite(p.conic[1]) && std::isfinite(p.conic[2]);
  return p;
}

template <typename S>
void ProjectBackward(const RasterCamera& cam, const BasicGaussianInputs<S>& gs, int i,
                     const ProjectionGradient<S>& gp, S* d_mean, S* d_log_scale, S* d_rotation,
                     S* d_opacity_logit) {
  Geometry g;
  if (!ComputeGeometry(cam, gs, i, &g) || !(g.det > 0)) return;
  const double z = g.pc[2];
  const double opacity = 1.0 / (1.0 + std::exp(-double(gs.opacity_logits[i])));
  *d_opacity_logit += static_cast<S>(gp.opacity * opacity * (1 - opacity));

  // Conic N = cov⁻¹: dL/dcov = -N (dL/dN) N, with the off-diagonal B counted in both places.
  const double N[2][2] = {{g.c / g.det, -g.b / g.det}, {-g.b / g.det, g.a / g.det}};
  const double GN[2][2] = {{gp.conic[0], 0.5 * gp.conic[1]}, {0.5 * gp.conic[1], gp.conic[2]}};
  double NG[2][2], Gc[2][2];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k) NG[r][k] = N[r][0] * GN[0][k] + N[r][1] * GN[1][k];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k) Gc[r][k] = -(NG[r][0] * N[0][k] + NG[r][1] * N[1][k]);

  // cov = Tm Sigma Tmᵀ: dL/dSigma = Tmᵀ Gc Tm, dL/dTm = 2 Gc Tm Sigma.
  double dSigma[3][3], dTm[2][3], TmSigma[2][3];
  for (int p = 0; p < 3; ++p)
    for (int n = 0; n < 3; ++n) {
      double sum = 0;
      for (int r = 0; r < 2; ++r)
        for (int k = 0; k < 2; ++k) sum += g.Tm[r][p] * Gc[r][k] * g.Tm[k][n];
      dSigma[p][n] = sum;
    }
  for (int r = 0; r < 2; ++r)
    for (int n = 0; n < 3; ++n)
      TmSigma[r][n] = g.Tm[r][0] * g.Sigma[0][n] + g.Tm[r][1] * g.Sigma[1][n] + g.Tm[r][2] * g.Sigma[2][n];
  for (int r = 0; r < 2; ++r)
    for (int n = 0; n < 3; ++n) dTm[r][n] = 2 * (Gc[r][0] * TmSigma[0][n] + Gc[r][1] * TmSigma[1][n]);
  // Tm = J Rc: dL/dJ = dL/dTm Rcᵀ.
  double dJ[2][3];
  for (int r = 0; r < 2; ++r)
    for (int p = 0; p < 3; ++p)
      dJ[r][p] = dTm[r][0] * cam.R[3 * p] + dTm[r][1] * cam.R[3 * p + 1] + dTm[r][2] * cam.R[3 * p + 2];

  // Camera-space mean: through the projected position, the depth, and the Jacobian entries.
  const double fx = cam.fx, fy = cam.fy;
  double d_pc[3] = {0, 0, 0};
  d_pc[0] += gp.u * fx / z;
  d_pc[1] += gp.v * fy / z;
  d_pc[2] += -gp.u * fx * g.pc[0] / (z * z) - gp.v * fy * g.pc[1] / (z * z) + gp.depth;
  d_pc[2] += dJ[0][0] * (-fx / (z * z)) + dJ[1][1] * (-fy / (z * z));
  // J02 = -fx tx / z²: with tx = x, d/dx = -fx / z² and d/dz = 2 fx x / z³; clamped, tx = k z and
  // J02 = -fx k / z, so d/dx = 0 and d/dz = fx tx / z³.
  const double z3 = z * z * z;
  d_pc[0] += g.clamped_x ? 0.0 : dJ[0][2] * (-fx / (z * z));
  d_pc[2] += dJ[0][2] * (g.clamped_x ? 1.0 : 2.0) * fx * g.tx / z3;
  d_pc[1] += g.clamped_y ? 0.0 : dJ[1][2] * (-fy / (z * z));
  d_pc[2] += dJ[1][2] * (g.clamped_y ? 1.0 : 2.0) * fy * g.ty / z3;
  for (int k = 0; k < 3; ++k)
    d_mean[k] += static_cast<S>(cam.R[k] * d_pc[0] + cam.R[3 + k] * d_pc[1] + cam.R[6 + k] * d_pc[2]);

  // Sigma = M Mᵀ with M = Rq diag(s): dL/dM = 2 dL/dSigma M.
  double dM[3][3];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      dM[r][k] = 2 * (dSigma[r][0] * g.M[0][k] + dSigma[r][1] * g.M[1][k] + dSigma[r][2] * g.M[2][k]);
  double dR[3][3];
  for (int k = 0; k < 3; ++k) {
    double ds = 0;
    for (int r = 0; r < 3; ++r) {
      ds += dM[r][k] * g.Rq[r][k];
      dR[r][k] = dM[r][k] * g.s[k];
    }
    d_log_scale[k] += static_cast<S>(ds * g.s[k]);
  }
  // Rotation matrix -> normalised quaternion -> raw quaternion.
  const double r = g.qn[0], x = g.qn[1], y = g.qn[2], w = g.qn[3];
  double dq[4];
  dq[0] = 2 * (-w * dR[0][1] + y * dR[0][2] + w * dR[1][0] - x * dR[1][2] - y * dR[2][0] + x * dR[2][1]);
  dq[1] = 2 * (y * dR[0][1] + w * dR[0][2] + y * dR[1][0] - 2 * x * dR[1][1] - r * dR[1][2] +
               w * dR[2][0] + r * dR[2][1] - 2 * x * dR[2][2]);
  dq[2] = 2 * (-2 * y * dR[0][0] + x * dR[0][1] + r * dR[0][2] + x * dR[1][0] + w * dR[1][2] -
               r * dR[2][0] + w * dR[2][1] - 2 * y * dR[2][2]);
  dq[3] = 2 * (-2 * w * dR[0][0] - r * dR[0][1] + x * dR[0][2] + r * dR[1][0] - 2 * w * dR[1][1] +
               y * dR[1][2] + x * dR[2][0] + y * dR[2][1]);
  const double dot = dq[0] * g.qn[0] + dq[1] * g.qn[1] + dq[2] * g.qn[2] + dq[3] * g.qn[3];
  for (int k = 0; k < 4; ++k) d_rotation[k] += static_cast<S>((dq[k] - g.qn[k] * dot) / g.q_norm);
}

template Projection<float> Project(const RasterCamera&, const BasicGaussianInputs<float>&, int);
template Projection<double> Project(const RasterCamera&, const BasicGaussianInputs<double>&, int);
template void ProjectBackward(const RasterCamera&, const BasicGaussianInputs<float>&, int,
                              const ProjectionGradient<float>&, float*, float*, float*, float*);
template void ProjectBackward(const RasterCamera&, const BasicGaussianInputs<double>&, int,
                              const ProjectionGradient<double>&, double*, double*, double*, double*);

}  // namespace sg::raster
