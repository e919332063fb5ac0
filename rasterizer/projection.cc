#include "rasterizer/projection.h"

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "rasterizer/blend_math.h"

#if defined(__AVX512F__) && defined(SG_LIBMVEC)
// glibc's vector math library (libmvec): 8-lane double exp and log, within 4 ulp.
extern "C" __m512d _ZGVeN8v_exp(__m512d);
extern "C" __m512d _ZGVeN8v_log(__m512d);
#define SG_HAVE_LIBMVEC 1
#endif

namespace sg::raster {
namespace {

// The projection runs in double so that nearly degenerate covariances keep their precision;
// results are stored as the input scalar. The arithmetic is written once for a lane type T:
// `double` (the double-precision path, one Gaussian at a time) or eight Gaussians in the lanes
// of a SIMD vector (the float path), with branches as masked selects.
using v8d = double __attribute__((vector_size(8 * sizeof(double))));
using v8l = int64_t __attribute__((vector_size(8 * sizeof(double))));

inline double Select(bool m, double a, double b) { return m ? a : b; }
inline v8d Select(v8l m, v8d a, v8d b) { return m ? a : b; }
inline bool And(bool a, bool b) { return a && b; }
inline v8l And(v8l a, v8l b) { return a & b; }
// Finite lanes: x - x is 0 exactly when x is neither infinite nor NaN.
template <typename T>
inline auto Finite(T x) {
  return x - x == 0;
}
template <typename T>
inline T Clamp(T x, double lo, double hi) {
  return Select(x < lo, T{} + lo, Select(x > hi, T{} + hi, x));
}

inline double Sqrt(double x) { return std::sqrt(x); }
inline double Exp(double x) { return std::exp(x); }
inline double Log(double x) { return std::log(x); }
template <typename F>
inline v8d PerLane(v8d x, F f) {
  for (int l = 0; l < 8; ++l) x[l] = f(x[l]);
  return x;
}
inline v8d Load8(const void* p) {
  v8d v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
inline v8d Sqrt(v8d x) {
#if defined(__AVX512F__)
  const __m512d r =
      _mm512_maskz_sqrt_pd(0xff, Load8(&x));  // (maskz: GCC 12 warns on the unmasked form)
  return Load8(&r);
#else
  return PerLane(x, [](double v) { return std::sqrt(v); });
#endif
}
#if defined(SG_HAVE_LIBMVEC)
// An 8-lane libmvec function on the lanes.
inline v8d Call8(__m512d (*f)(__m512d), v8d x) {
  const __m512d r = f(Load8(&x));
  return Load8(&r);
}
inline v8d Exp(v8d x) { return Call8(_ZGVeN8v_exp, x); }
inline v8d Log(v8d x) { return Call8(_ZGVeN8v_log, x); }
#else
inline v8d Exp(v8d x) {
  return PerLane(x, [](double v) { return std::exp(v); });
}
inline v8d Log(v8d x) {
  return PerLane(x, [](double v) { return std::log(v); });
}
#endif

template <typename T>
struct Mask;
template <>
struct Mask<double> {
  using type = bool;
};
template <>
struct Mask<v8d> {
  using type = v8l;
};

// One Gaussian's inputs (or eight, one per lane).
template <typename T>
struct GaussianLanes {
  T mean[3], q[4], log_scale[3], opacity_logit;
};

template <typename T>
struct Geometry {
  using M = typename Mask<T>::type;
  M valid;     // in front of the near plane with finite inputs and a positive determinant
  T pc[3];     // camera-space mean
  T qn[4];     // normalised quaternion (w, x, y, z)
  T q_norm;    // |raw quaternion|
  T Rq[3][3];  // rotation of the Gaussian
  T s[3];      // scales
  T M3[3][3];  // Rq diag(s)
  T Sigma[3][3];
  T tx, ty;  // clamped x, y used in the Jacobian (3DGS)
  M clamped_x, clamped_y;
  T J[2][3];
  T Tm[2][3];  // J Rc
  T a, b, c;   // 2D covariance with the low-pass
  T det;
  T opacity;
};

template <typename T>
void RotationFromQuaternion(const T q[4], T R[3][3]) {
  const T r = q[0], x = q[1], y = q[2], z = q[3];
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

template <typename T>
Geometry<T> ComputeGeometry(const RasterCamera& cam, const GaussianLanes<T>& in) {
  Geometry<T> g;
  for (int r = 0; r < 3; ++r)
    g.pc[r] = cam.R[3 * r] * in.mean[0] + cam.R[3 * r + 1] * in.mean[1] +
              cam.R[3 * r + 2] * in.mean[2] + cam.t[r];
  const T z = g.pc[2];
  g.q_norm = Sqrt(in.q[0] * in.q[0] + in.q[1] * in.q[1] + in.q[2] * in.q[2] + in.q[3] * in.q[3]);
  g.valid = And(And(z > double(cam.near_plane), And(Finite(g.pc[0]), Finite(g.pc[1]))),
                And(g.q_norm > 0, Finite(g.q_norm)));
  for (int k = 0; k < 4; ++k) g.qn[k] = in.q[k] / g.q_norm;
  RotationFromQuaternion(g.qn, g.Rq);
  for (int k = 0; k < 3; ++k) g.s[k] = Exp(in.log_scale[k]);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) g.M3[r][k] = g.Rq[r][k] * g.s[k];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      g.Sigma[r][k] = g.M3[r][0] * g.M3[k][0] + g.M3[r][1] * g.M3[k][1] + g.M3[r][2] * g.M3[k][2];

  // Jacobian of the perspective projection, with x/z and y/z clamped to 1.3 tan(fov / 2).
  const double lim_x = kFrustumSlack * 0.5 * cam.width / cam.fx;
  const double lim_y = kFrustumSlack * 0.5 * cam.height / cam.fy;
  const T xz = g.pc[0] / z, yz = g.pc[1] / z;
  g.clamped_x = (xz < -lim_x) | (xz > lim_x);
  g.clamped_y = (yz < -lim_y) | (yz > lim_y);
  g.tx = Clamp(xz, -lim_x, lim_x) * z;
  g.ty = Clamp(yz, -lim_y, lim_y) * z;
  g.J[0][0] = cam.fx / z;
  g.J[0][1] = T{};
  g.J[0][2] = -cam.fx * g.tx / (z * z);
  g.J[1][0] = T{};
  g.J[1][1] = cam.fy / z;
  g.J[1][2] = -cam.fy * g.ty / (z * z);
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 3; ++k)
      g.Tm[r][k] = g.J[r][0] * cam.R[k] + g.J[r][1] * cam.R[3 + k] + g.J[r][2] * cam.R[6 + k];
  T cov[2][2];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k) {
      T sum{};
      for (int p = 0; p < 3; ++p)
        for (int n = 0; n < 3; ++n) sum += g.Tm[r][p] * g.Sigma[p][n] * g.Tm[k][n];
      cov[r][k] = sum;
    }
  g.a = cov[0][0] + kLowPass;
  g.b = 0.5 * (cov[0][1] + cov[1][0]);
  g.c = cov[1][1] + kLowPass;
  g.det = g.a * g.c - g.b * g.b;
  g.valid = And(g.valid, And(Finite(g.det), g.det > 0));
  g.opacity = 1.0 / (1.0 + Exp(-in.opacity_logit));
  return g;
}

// The projected quantities of one Gaussian (or eight), in double.
template <typename T>
struct ProjectedLanes {
  T u, v, conic[3], depth, extent2, half_width, half_height;
};

template <typename T>
ProjectedLanes<T> ProjectLanes(const RasterCamera& cam, const Geometry<T>& g) {
  ProjectedLanes<T> p;
  const T z = g.pc[2];
  p.u = cam.fx * g.pc[0] / z + cam.cx;
  p.v = cam.fy * g.pc[1] / z + cam.cy;
  p.depth = z;
  p.conic[0] = g.c / g.det;
  p.conic[1] = -g.b / g.det;
  p.conic[2] = g.a / g.det;
  // alpha >= 1/255 needs power >= -ln(255 opacity): a Mahalanobis radius² of 2 ln(255 opacity),
  // widened a little so float rounding never drops a pixel the blend would keep.
  p.extent2 = 2.0 * Log(g.opacity / kMinAlpha) * (1 + 1e-3) + 1e-3;
  p.half_width = Sqrt(p.extent2 * g.a) + 1e-3;
  p.half_height = Sqrt(p.extent2 * g.c) + 1e-3;
  return p;
}

// ProjectionGradient in lanes.
template <typename T>
struct GradientLanes {
  T u, v, conic[3], opacity, depth;
};

// Chains the gradients `gp` (of one Gaussian or eight) back to the Gaussian's parameters.
template <typename T>
struct ParameterGradients {
  T mean[3], log_scale[3], rotation[4], opacity_logit;
};
template <typename T>
ParameterGradients<T> BackwardLanes(const RasterCamera& cam, const Geometry<T>& g,
                                    const GradientLanes<T>& gp) {
  ParameterGradients<T> out;
  const T z = g.pc[2];
  out.opacity_logit = gp.opacity * g.opacity * (1 - g.opacity);

  // Conic N = cov⁻¹: dL/dcov = -N (dL/dN) N, with the off-diagonal B counted in both places.
  const T N[2][2] = {{g.c / g.det, -g.b / g.det}, {-g.b / g.det, g.a / g.det}};
  const T GN[2][2] = {{gp.conic[0], 0.5 * gp.conic[1]}, {0.5 * gp.conic[1], gp.conic[2]}};
  T NG[2][2], Gc[2][2];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k) NG[r][k] = N[r][0] * GN[0][k] + N[r][1] * GN[1][k];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k) Gc[r][k] = -(NG[r][0] * N[0][k] + NG[r][1] * N[1][k]);

  // cov = Tm Sigma Tmᵀ: dL/dSigma = Tmᵀ Gc Tm, dL/dTm = 2 Gc Tm Sigma.
  T dSigma[3][3], dTm[2][3], TmSigma[2][3];
  for (int p = 0; p < 3; ++p)
    for (int n = 0; n < 3; ++n) {
      T sum{};
      for (int r = 0; r < 2; ++r)
        for (int k = 0; k < 2; ++k) sum += g.Tm[r][p] * Gc[r][k] * g.Tm[k][n];
      dSigma[p][n] = sum;
    }
  for (int r = 0; r < 2; ++r)
    for (int n = 0; n < 3; ++n)
      TmSigma[r][n] =
          g.Tm[r][0] * g.Sigma[0][n] + g.Tm[r][1] * g.Sigma[1][n] + g.Tm[r][2] * g.Sigma[2][n];
  for (int r = 0; r < 2; ++r)
    for (int n = 0; n < 3; ++n)
      dTm[r][n] = 2 * (Gc[r][0] * TmSigma[0][n] + Gc[r][1] * TmSigma[1][n]);
  // Tm = J Rc: dL/dJ = dL/dTm Rcᵀ.
  T dJ[2][3];
  for (int r = 0; r < 2; ++r)
    for (int p = 0; p < 3; ++p)
      dJ[r][p] =
          dTm[r][0] * cam.R[3 * p] + dTm[r][1] * cam.R[3 * p + 1] + dTm[r][2] * cam.R[3 * p + 2];

  // Camera-space mean: through the projected position, the depth, and the Jacobian entries.
  const double fx = cam.fx, fy = cam.fy;
  const T z2 = z * z, z3 = z2 * z;
  T d_pc[3];
  d_pc[0] = gp.u * fx / z;
  d_pc[1] = gp.v * fy / z;
  d_pc[2] = -gp.u * fx * g.pc[0] / z2 - gp.v * fy * g.pc[1] / z2 + gp.depth;
  d_pc[2] += dJ[0][0] * (-fx / z2) + dJ[1][1] * (-fy / z2);
  // J02 = -fx tx / z²: with tx = x, d/dx = -fx / z² and d/dz = 2 fx x / z³; clamped, tx = k z and
  // J02 = -fx k / z, so d/dx = 0 and d/dz = fx tx / z³.
  d_pc[0] += Select(g.clamped_x, T{}, dJ[0][2] * (-fx / z2));
  d_pc[2] += dJ[0][2] * Select(g.clamped_x, T{} + 1.0, T{} + 2.0) * fx * g.tx / z3;
  d_pc[1] += Select(g.clamped_y, T{}, dJ[1][2] * (-fy / z2));
  d_pc[2] += dJ[1][2] * Select(g.clamped_y, T{} + 1.0, T{} + 2.0) * fy * g.ty / z3;
  for (int k = 0; k < 3; ++k)
    out.mean[k] = cam.R[k] * d_pc[0] + cam.R[3 + k] * d_pc[1] + cam.R[6 + k] * d_pc[2];

  // Sigma = M Mᵀ with M = Rq diag(s): dL/dM = 2 dL/dSigma M.
  T dM[3][3];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      dM[r][k] =
          2 * (dSigma[r][0] * g.M3[0][k] + dSigma[r][1] * g.M3[1][k] + dSigma[r][2] * g.M3[2][k]);
  T dR[3][3];
  for (int k = 0; k < 3; ++k) {
    T ds{};
    for (int r = 0; r < 3; ++r) {
      ds += dM[r][k] * g.Rq[r][k];
      dR[r][k] = dM[r][k] * g.s[k];
    }
    out.log_scale[k] = ds * g.s[k];
  }
  // Rotation matrix -> normalised quaternion -> raw quaternion.
  const T r = g.qn[0], x = g.qn[1], y = g.qn[2], w = g.qn[3];
  T dq[4];
  dq[0] = 2 * (-w * dR[0][1] + y * dR[0][2] + w * dR[1][0] - x * dR[1][2] - y * dR[2][0] +
               x * dR[2][1]);
  dq[1] = 2 * (y * dR[0][1] + w * dR[0][2] + y * dR[1][0] - 2 * x * dR[1][1] - r * dR[1][2] +
               w * dR[2][0] + r * dR[2][1] - 2 * x * dR[2][2]);
  dq[2] = 2 * (-2 * y * dR[0][0] + x * dR[0][1] + r * dR[0][2] + x * dR[1][0] + w * dR[1][2] -
               r * dR[2][0] + w * dR[2][1] - 2 * y * dR[2][2]);
  dq[3] = 2 * (-2 * w * dR[0][0] - r * dR[0][1] + x * dR[0][2] + r * dR[1][0] - 2 * w * dR[1][1] +
               y * dR[1][2] + x * dR[2][0] + y * dR[2][1]);
  const T dot = dq[0] * g.qn[0] + dq[1] * g.qn[1] + dq[2] * g.qn[2] + dq[3] * g.qn[3];
  for (int k = 0; k < 4; ++k) out.rotation[k] = (dq[k] - g.qn[k] * dot) / g.q_norm;
  return out;
}

// Gaussian `i`'s inputs into lane `l` (T = v8d) or into the scalar (T = double, l = 0).
template <typename T>
inline double& LaneOf(T& v, int l) {
  if constexpr (sizeof(T) == sizeof(double)) {
    (void)l;
    return v;
  } else {
    return reinterpret_cast<double*>(&v)[l];
  }
}
template <typename T, typename S>
void LoadLane(const BasicGaussianInputs<S>& gs, int i, int l, GaussianLanes<T>* in) {
  for (int k = 0; k < 3; ++k) LaneOf(in->mean[k], l) = gs.means[3 * static_cast<size_t>(i) + k];
  for (int k = 0; k < 4; ++k) LaneOf(in->q[k], l) = gs.rotations[4 * static_cast<size_t>(i) + k];
  for (int k = 0; k < 3; ++k)
    LaneOf(in->log_scale[k], l) = gs.log_scales[3 * static_cast<size_t>(i) + k];
  LaneOf(in->opacity_logit, l) = gs.opacity_logits[i];
}
inline bool MaskLane(bool m, int) { return m; }
inline bool MaskLane(const v8l& m, int l) { return m[l] != 0; }

// Lanes of the batch [begin, begin + count): T = double one at a time for double inputs, eight
// at once for float inputs (lanes past `count` repeat Gaussian `begin`).
template <typename S>
using LanesFor = std::conditional_t<std::is_same_v<S, float>, v8d, double>;
template <typename S>
constexpr int kLanes = std::is_same_v<S, float> ? 8 : 1;

template <typename S, typename T>
Projection<S> StoreProjection(const Geometry<T>& g, const ProjectedLanes<T>& p, int l) {
  Projection<S> out;
  if (!MaskLane(g.valid, l)) return out;
  T opacity = g.opacity;
  out.opacity = static_cast<S>(LaneOf(opacity, l));
  if (!(out.opacity >= kMinAlpha))
    return out;  // alpha = opacity * G <= opacity never reaches 1/255
  ProjectedLanes<T> q = p;
  out.u = static_cast<S>(LaneOf(q.u, l));
  out.v = static_cast<S>(LaneOf(q.v, l));
  out.depth = static_cast<S>(LaneOf(q.depth, l));
  for (int k = 0; k < 3; ++k) out.conic[k] = static_cast<S>(LaneOf(q.conic[k], l));
  out.extent2 = static_cast<S>(LaneOf(q.extent2, l));
  out.half_width = static_cast<S>(LaneOf(q.half_width, l));
  out.half_height = static_cast<S>(LaneOf(q.half_height, l));
  out.visible = std::isfinite(out.u) && std::isfinite(out.v) && std::isfinite(out.half_width) &&
                std::isfinite(out.half_height) && std::isfinite(out.conic[0]) &&
                std::isfinite(out.conic[1]) && std::isfinite(out.conic[2]);
  return out;
}

}  // namespace

template <typename S>
void ProjectBatch(const RasterCamera& cam, const BasicGaussianInputs<S>& gs, int begin, int count,
                  Projection<S>* out) {
  using T = LanesFor<S>;
  constexpr int L = kLanes<S>;
  for (int b = 0; b < count; b += L) {
    GaussianLanes<T> in;
    for (int l = 0; l < L; ++l) LoadLane(gs, begin + b + (b + l < count ? l : 0), l, &in);
    const Geometry<T> g = ComputeGeometry(cam, in);
    const ProjectedLanes<T> p = ProjectLanes(cam, g);
    for (int l = 0; l < L && b + l < count; ++l) out[b + l] = StoreProjection<S>(g, p, l);
  }
}

template <typename S>
void ProjectBackwardBatch(const RasterCamera& cam, const BasicGaussianInputs<S>& gs, int begin,
                          int count, const ProjectionGradient<S>* gradients, const uint8_t* active,
                          S* d_means, S* d_log_scales, S* d_rotations, S* d_opacity_logits) {
  using T = LanesFor<S>;
  constexpr int L = kLanes<S>;
  for (int b = 0; b < count; b += L) {
    GaussianLanes<T> in;
    GradientLanes<T> gp;
    for (int l = 0; l < L; ++l) {
      const int k = b + (b + l < count ? l : 0);
      LoadLane(gs, begin + k, l, &in);
      const ProjectionGradient<S>& src = gradients[k];
      LaneOf(gp.u, l) = src.u;
      LaneOf(gp.v, l) = src.v;
      for (int c = 0; c < 3; ++c) LaneOf(gp.conic[c], l) = src.conic[c];
      LaneOf(gp.opacity, l) = src.opacity;
      LaneOf(gp.depth, l) = src.depth;
    }
    const Geometry<T> g = ComputeGeometry(cam, in);
    ParameterGradients<T> d = BackwardLanes(cam, g, gp);
    for (int l = 0; l < L && b + l < count; ++l) {
      const size_t i = static_cast<size_t>(begin + b + l);
      const bool on = active[b + l] && MaskLane(g.valid, l);  // zero where not visible
      for (int k = 0; k < 3; ++k)
        d_means[3 * i + k] = on ? static_cast<S>(LaneOf(d.mean[k], l)) : S(0);
      for (int k = 0; k < 3; ++k)
        d_log_scales[3 * i + k] = on ? static_cast<S>(LaneOf(d.log_scale[k], l)) : S(0);
      for (int k = 0; k < 4; ++k)
        d_rotations[4 * i + k] = on ? static_cast<S>(LaneOf(d.rotation[k], l)) : S(0);
      d_opacity_logits[i] = on ? static_cast<S>(LaneOf(d.opacity_logit, l)) : S(0);
    }
  }
}

template void ProjectBatch(const RasterCamera&, const BasicGaussianInputs<float>&, int, int,
                           Projection<float>*);
template void ProjectBatch(const RasterCamera&, const BasicGaussianInputs<double>&, int, int,
                           Projection<double>*);
template void ProjectBackwardBatch(const RasterCamera&, const BasicGaussianInputs<float>&, int, int,
                                   const ProjectionGradient<float>*, const uint8_t*, float*, float*,
                                   float*, float*);
template void ProjectBackwardBatch(const RasterCamera&, const BasicGaussianInputs<double>&, int,
                                   int, const ProjectionGradient<double>*, const uint8_t*, double*,
                                   double*, double*, double*);

}  // namespace sg::raster
