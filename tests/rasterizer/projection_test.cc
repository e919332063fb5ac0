// The EWA projection against 3DGS's conventions worked out by hand (OpenCV camera axes, the
// Jacobian's x/z and y/z clamped at 1.3 tan(fov / 2), 0.3 px² on the covariance's diagonal, the
// near plane at z = 0.2), and its backward against finite differences, in double and in the float
// path's eight-Gaussian batches.
#include "rasterizer/projection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace sg::raster {
namespace {

// 120 x 90 pixels, principal point off centre: the clamp is at |x/z| <= 1.3 * 60 / 150 = 0.52
// and |y/z| <= 1.3 * 45 / 140 = 0.418.
RasterCamera Camera() {
  RasterCamera c;
  c.width = 120;
  c.height = 90;
  c.fx = 150;
  c.fy = 140;
  c.cx = 61;
  c.cy = 44;
  return c;
}

struct Gaussian {
  double mean[3], log_scale[3], rotation[4], opacity_logit;
};

Gaussian AxisAligned(double x, double y, double z, double sx, double sy, double sz) {
  return {{x, y, z}, {std::log(sx), std::log(sy), std::log(sz)}, {1, 0, 0, 0}, 1.5};
}

// Gaussians as the rasterizer's inputs, in S.
template <typename S>
struct Inputs {
  std::vector<S> means, log_scales, rotations, logits;
  explicit Inputs(const std::vector<Gaussian>& gs) {
    for (const Gaussian& g : gs) {
      means.insert(means.end(), g.mean, g.mean + 3);
      log_scales.insert(log_scales.end(), g.log_scale, g.log_scale + 3);
      rotations.insert(rotations.end(), g.rotation, g.rotation + 4);
      logits.push_back(static_cast<S>(g.opacity_logit));
    }
  }
  BasicGaussianInputs<S> Get() const {
    return {static_cast<int>(logits.size()),
            1,
            means.data(),
            log_scales.data(),
            rotations.data(),
            logits.data(),
            nullptr};
  }
};

template <typename S>
std::vector<Projection<S>> Project(const RasterCamera& camera, const std::vector<Gaussian>& gs) {
  const Inputs<S> in(gs);
  std::vector<Projection<S>> out(gs.size());
  ProjectBatch(camera, in.Get(), 0, static_cast<int>(gs.size()), out.data());
  return out;
}

// 3DGS's projection of a Gaussian with scales (sx, sy, sz) along the camera's axes at camera point
// (x, y, z): cov = J diag(sx², sy², sz²) Jᵀ + 0.3 I with J = [fx/z 0 -fx tx/z²; 0 fy/z -fy ty/z²],
// tx = z clamp(x/z, ±1.3 W / (2 fx)) and ty likewise; the conic is cov⁻¹.
struct Expected {
  double u, v, depth, conic[3], cov[3];  // cov: (a, b, c) of [a b; b c]
};
Expected ByHand(const RasterCamera& cam, double x, double y, double z, double sx, double sy,
                double sz) {
  const double lim_x = 1.3 * 0.5 * cam.width / cam.fx, lim_y = 1.3 * 0.5 * cam.height / cam.fy;
  const double tx = std::clamp(x / z, -lim_x, lim_x) * z, ty = std::clamp(y / z, -lim_y, lim_y) * z;
  const double j00 = cam.fx / z, j02 = -cam.fx * tx / (z * z);
  const double j11 = cam.fy / z, j12 = -cam.fy * ty / (z * z);
  Expected e;
  e.u = cam.fx * x / z + cam.cx;
  e.v = cam.fy * y / z + cam.cy;
  e.depth = z;
  const double a = j00 * j00 * sx * sx + j02 * j02 * sz * sz + 0.3;
  const double b = j02 * j12 * sz * sz;
  const double c = j11 * j11 * sy * sy + j12 * j12 * sz * sz + 0.3;
  const double det = a * c - b * b;
  e.conic[0] = c / det;
  e.conic[1] = -b / det;
  e.conic[2] = a / det;
  e.cov[0] = a;
  e.cov[1] = b;
  e.cov[2] = c;
  return e;
}

double Sigmoid(double x) { return 1 / (1 + std::exp(-x)); }

// Projection p against e within `tol` relative; its box holds the ellipse where alpha can reach
// 1/255 (Mahalanobis radius² 2 ln(255 opacity)) with at most 0.1% + 0.01 px to spare.
template <typename S>
void ExpectProjection(const Projection<S>& p, const Expected& e, double opacity, double tol) {
  ASSERT_TRUE(p.visible);
  auto near = [&](double got, double want, const char* what) {
    EXPECT_NEAR(got, want, tol * std::max(1.0, std::abs(want))) << what;
  };
  near(p.u, e.u, "u");
  near(p.v, e.v, "v");
  near(p.depth, e.depth, "depth");
  near(p.opacity, opacity, "opacity");
  const double conic_scale = std::max({std::abs(e.conic[0]), std::abs(e.conic[2])});
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(p.conic[k], e.conic[k], tol * conic_scale) << "conic " << k;
  const double r2 = 2 * std::log(255 * opacity);
  EXPECT_GE(p.extent2, r2 * (1 - tol));
  EXPECT_LE(p.extent2, r2 * 1.002 + 0.002);
  EXPECT_GE(p.half_width, std::sqrt(r2 * e.cov[0]) * (1 - tol));
  EXPECT_LE(p.half_width, std::sqrt(r2 * e.cov[0]) * 1.001 + 0.01);
  EXPECT_GE(p.half_height, std::sqrt(r2 * e.cov[2]) * (1 - tol));
  EXPECT_LE(p.half_height, std::sqrt(r2 * e.cov[2]) * 1.001 + 0.01);
}

// Axis-aligned Gaussians on the axis, off it, and clamped in x or y (the mean still projects
// unclamped), with an identity camera, then rotated by a quaternion (not normalised) and seen by a
// rotated, translated camera; 11 Gaussians so that the float path fills one batch of 8 and part of
// another.
struct Case {
  Gaussian g;
  Expected e;
};
std::vector<Case> Cases(const RasterCamera& cam) {
  std::vector<Case> cases;
  auto add = [&](double x, double y, double z, double sx, double sy, double sz) {
    cases.push_back({AxisAligned(x, y, z, sx, sy, sz), ByHand(cam, x, y, z, sx, sy, sz)});
  };
  add(0, 0, 2, 0.1, 0.05, 0.3);
  add(0.3, -0.2, 2.5, 0.02, 0.04, 0.1);
  add(-0.4, 0.5, 4, 0.2, 0.01, 0.05);
  add(2.0, 0.1, 2.0, 0.05, 0.06, 0.2);      // x/z = 1 > 0.52
  add(-3.0, 0.2, 2.5, 0.05, 0.06, 0.2);     // x/z = -1.2
  add(0.1, -1.5, 2.0, 0.03, 0.02, 0.15);    // y/z = -0.75 < -0.418
  add(0.1, 1.2, 1.5, 0.03, 0.02, 0.15);     // y/z = 0.8
  add(0.05, 0.02, 0.25, 0.01, 0.01, 0.01);  // just past the near plane
  // 90° about z: the Gaussian's x axis along the camera's y, so sx and sy trade places.
  Gaussian g = AxisAligned(0.2, 0.1, 3, 0.08, 0.02, 0.1);
  const double h = std::sqrt(0.5);
  const double q_z[4] = {2.5 * h, 0, 0, 2.5 * h};
  std::copy_n(q_z, 4, g.rotation);
  cases.push_back({g, ByHand(cam, 0.2, 0.1, 3, 0.02, 0.08, 0.1)});
  // 90° about x: the y axis along z, the z axis along -y; and a lower opacity.
  g = AxisAligned(-0.3, 0.2, 2, 0.05, 0.2, 0.01);
  const double q_x[4] = {0.7 * h, 0.7 * h, 0, 0};
  std::copy_n(q_x, 4, g.rotation);
  g.opacity_logit = -0.5;
  cases.push_back({g, ByHand(cam, -0.3, 0.2, 2, 0.05, 0.01, 0.2)});
  return cases;
}

TEST(Projection, MatchesTheHandComputation) {
  const RasterCamera cam = Camera();
  const std::vector<Case> cases = Cases(cam);
  std::vector<Gaussian> gs;
  for (const Case& c : cases) gs.push_back(c.g);
  const std::vector<Projection<double>> pd = Project<double>(cam, gs);
  const std::vector<Projection<float>> pf = Project<float>(cam, gs);
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(i);
    const double opacity = Sigmoid(cases[i].g.opacity_logit);
    // Within 1e-7 in double: the low-pass and the clamp are 3DGS's float constants 0.3f and 1.3f.
    ExpectProjection(pd[i], cases[i].e, opacity, 1e-7);
    ExpectProjection(pf[i], cases[i].e, opacity, 2e-6);
  }
}

// A rotated, translated camera: x_cam = R x_world + t with R 90° about the optical axis, so a
// Gaussian axis-aligned in the world has its world y axis along the camera's -x.
TEST(Projection, CameraPose) {
  RasterCamera cam = Camera();
  const float R[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  std::copy_n(R, 9, cam.R);
  cam.t[0] = 0.1f;
  cam.t[1] = 0.25f;
  cam.t[2] = 0.5f;
  // Camera point (0.3 + 0.1, -0.2 + 0.25, 1.5 + 0.5).
  const Gaussian g = AxisAligned(-0.2, -0.3, 1.5, 0.07, 0.03, 0.12);
  const double x = 0.3 + double(0.1f), y = -0.2 + double(0.25f), z = 1.5 + double(0.5f);
  const Expected e = ByHand(cam, x, y, z, 0.03, 0.07, 0.12);
  ExpectProjection(Project<double>(cam, {g})[0], e, Sigmoid(g.opacity_logit), 1e-7);
  ExpectProjection(Project<float>(cam, {g})[0], e, Sigmoid(g.opacity_logit), 2e-6);
}

// Culled: at or behind the near plane (camera z must exceed it), opacity under 1/255 (alpha never
// reaches it), non-finite means or a zero quaternion.
TEST(Projection, Culling) {
  RasterCamera cam = Camera();
  auto visible = [&](const Gaussian& g) {
    const bool d = Project<double>(cam, {g})[0].visible, f = Project<float>(cam, {g})[0].visible;
    EXPECT_EQ(d, f);
    return d;
  };
  auto at_z = [](double z) { return AxisAligned(0, 0, z, 0.01, 0.01, 0.01); };
  EXPECT_FALSE(visible(at_z(double(0.2f))));
  EXPECT_TRUE(visible(at_z(0.2001)));
  EXPECT_FALSE(visible(at_z(0.1)));
  EXPECT_FALSE(visible(at_z(0)));
  EXPECT_FALSE(visible(at_z(-3)));
  cam.near_plane = 1;
  EXPECT_FALSE(visible(at_z(0.9)));
  EXPECT_FALSE(visible(at_z(1)));
  EXPECT_TRUE(visible(at_z(1.1)));
  cam.near_plane = 0.2f;

  Gaussian g = at_z(2);
  auto logit = [](double p) { return std::log(p / (1 - p)); };
  g.opacity_logit = logit(0.9 / 255);
  EXPECT_FALSE(visible(g));
  g.opacity_logit = logit(1.1 / 255);
  EXPECT_TRUE(visible(g));

  g = at_z(2);
  g.mean[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(visible(g));
  g = at_z(2);
  g.mean[1] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(visible(g));
  g = at_z(2);
  std::fill_n(g.rotation, 4, 0.0);
  EXPECT_FALSE(visible(g));
}

// The projected quantities weighted into one loss, and their weights as ProjectionGradients.
struct Weights {
  double u, v, conic[3], opacity, depth;
  template <typename S>
  double Loss(const Projection<S>& p) const {
    return u * p.u + v * p.v + conic[0] * p.conic[0] + conic[1] * p.conic[1] +
           conic[2] * p.conic[2] + opacity * p.opacity + depth * p.depth;
  }
  template <typename S>
  ProjectionGradient<S> Gradient() const {
    ProjectionGradient<S> g;
    g.u = static_cast<S>(u);
    g.v = static_cast<S>(v);
    for (int k = 0; k < 3; ++k) g.conic[k] = static_cast<S>(conic[k]);
    g.opacity = static_cast<S>(opacity);
    g.depth = static_cast<S>(depth);
    return g;
  }
};

// Random Gaussians (rotations not normalised) before a rotated, translated camera, some clamped
// in x or y, two of them culled (behind the camera; in front but inactive).
struct BackwardScene {
  RasterCamera cam = Camera();
  std::vector<Gaussian> gs;
  std::vector<Weights> weights;
  std::vector<uint8_t> active;
};
BackwardScene MakeBackwardScene() {
  BackwardScene s;
  const double a = 0.3, b = -0.2;  // about z, then about x
  const double R[9] = {std::cos(a),
                       -std::sin(a) * std::cos(b),
                       std::sin(a) * std::sin(b),
                       std::sin(a),
                       std::cos(a) * std::cos(b),
                       -std::cos(a) * std::sin(b),
                       0,
                       std::sin(b),
                       std::cos(b)};
  for (int k = 0; k < 9; ++k) s.cam.R[k] = static_cast<float>(R[k]);
  s.cam.t[0] = 0.2f;
  s.cam.t[1] = -0.1f;
  s.cam.t[2] = 0.4f;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(-1, 1), depth(1, 5);
  // Camera points x/z, y/z: inside the clamp, then clamped in x, in y and in both.
  const double xz[] = {0.1, -0.3, 0.45, 0.0, 0.2, -0.1, 0.9, -1.1, 0.2, 0.05, 0.8, 0.3, 0.0};
  const double yz[] = {0.2, 0.1, -0.3, 0.35, -0.05, 0.0, 0.1, 0.0, 0.7, -0.9, -0.6, 0.1, 0.0};
  for (int i = 0; i < 13; ++i) {
    const double z = i == 12 ? -2.0 : depth(rng), pc[3] = {xz[i] * z, yz[i] * z, z};
    Gaussian g;
    // World point: R^T (pc - t).
    for (int k = 0; k < 3; ++k)
      g.mean[k] = R[k] * (pc[0] - s.cam.t[0]) + R[3 + k] * (pc[1] - s.cam.t[1]) +
                  R[6 + k] * (pc[2] - s.cam.t[2]);
    for (double& v : g.log_scale) v = std::log(0.05) + 0.7 * n(rng);
    for (double& v : g.rotation) v = n(rng);
    g.opacity_logit = 2 * u(rng);
    s.gs.push_back(g);
    s.weights.push_back({n(rng), n(rng), {30 * n(rng), 30 * n(rng), 30 * n(rng)}, n(rng), n(rng)});
    s.active.push_back(i != 11);
  }
  return s;
}

// Gradients of the weighted loss: rows of 11 (mean, log scale, rotation, opacity logit).
template <typename S>
std::vector<double> Analytic(const BackwardScene& s) {
  const Inputs<S> in(s.gs);
  const int n = static_cast<int>(s.gs.size());
  std::vector<ProjectionGradient<S>> grads;
  for (const Weights& w : s.weights) grads.push_back(w.Gradient<S>());
  std::vector<S> dm(3 * n, S(7)), ds(3 * n, S(7)), dr(4 * n, S(7)), dl(n, S(7));  // overwritten
  ProjectBackwardBatch(s.cam, in.Get(), 0, n, grads.data(), s.active.data(), dm.data(), ds.data(),
                       dr.data(), dl.data());
  std::vector<double> out;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) out.push_back(dm[3 * i + k]);
    for (int k = 0; k < 3; ++k) out.push_back(ds[3 * i + k]);
    for (int k = 0; k < 4; ++k) out.push_back(dr[4 * i + k]);
    out.push_back(dl[i]);
  }
  return out;
}

double& Parameter(Gaussian& g, int k) {
  if (k < 3) return g.mean[k];
  if (k < 6) return g.log_scale[k - 3];
  if (k < 10) return g.rotation[k - 6];
  return g.opacity_logit;
}

TEST(Projection, BackwardMatchesFiniteDifferences) {
  const BackwardScene s = MakeBackwardScene();
  const std::vector<double> analytic = Analytic<double>(s), analytic_f = Analytic<float>(s);
  for (size_t i = 0; i < s.gs.size(); ++i) {
    const bool visible = Project<double>(s.cam, {s.gs[i]})[0].visible;
    ASSERT_EQ(visible, i != 12) << i;
    if (!visible || !s.active[i]) {
      for (int k = 0; k < 11; ++k) {
        EXPECT_EQ(analytic[11 * i + k], 0.0) << i;
        EXPECT_EQ(analytic_f[11 * i + k], 0.0) << i;
      }
      continue;
    }
    std::array<double, 11> fd;
    double scale = 0;
    for (int k = 0; k < 11; ++k) {
      const double h = 1e-6;
      Gaussian plus = s.gs[i], minus = s.gs[i];
      Parameter(plus, k) += h;
      Parameter(minus, k) -= h;
      fd[k] = (s.weights[i].Loss(Project<double>(s.cam, {plus})[0]) -
               s.weights[i].Loss(Project<double>(s.cam, {minus})[0])) /
              (2 * h);
      scale = std::max(scale, std::abs(fd[k]));
    }
    for (int k = 0; k < 11; ++k) {
      EXPECT_NEAR(analytic[11 * i + k], fd[k], 1e-6 * scale) << "gaussian " << i << " param " << k;
      EXPECT_NEAR(analytic_f[11 * i + k], fd[k], 1e-4 * scale)
          << "float, gaussian " << i << " param " << k;
    }
  }
}

}  // namespace
}  // namespace sg::raster
