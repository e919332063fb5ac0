// EWA projection of one 3D Gaussian to the image (3DGS: clamped-Jacobian 2D covariance plus the
// 0.3 px low-pass), and its exact backward.
#pragma once

#include "rasterizer/rasterizer.h"

namespace sg::raster {

template <typename S>
struct Projection {
  bool visible = false;  // in front of the near plane, valid footprint, opacity able to reach 1/255
  S u = 0, v = 0;    // projected mean in pixels (pixel centres at +0.5)
  S conic[3] = {0, 0, 0};  // inverse 2D covariance [A B; B C] as (A, B, C)
  S opacity = 0;
  S depth = 0;  // camera z
  // Where alpha can reach 1/255: Mahalanobis radius² and its bounding box half-sizes in pixels.
  S extent2 = 0, half_width = 0, half_height = 0;
};

// Gradients of a loss with respect to the projected quantities of one Gaussian.
template <typename S>
struct ProjectionGradient {
  S u = 0, v = 0;
  S conic[3] = {0, 0, 0};
  S opacity = 0;  // with respect to the opacity (not the logit)
  S depth = 0;    // with respect to camera z as rendered in the depth map
};

template <typename S>
Projection<S> Project(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians, int index);

// Chains `g` back to the Gaussian's parameters; adds nothing where it was not visible.
template <typename S>
void ProjectBackward(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians, int index,
                     const ProjectionGradient<S>& g, S* d_mean, S* d_log_scale, S* d_rotation,
                     S* d_opacity_logit);

}  // namespace sg::raster
