// EWA projection of one 3D Gaussian to the image (3DGS: clamped-Jacobian 2D covariance plus the
// 0.3 px low-pass), and its exact backward.
#pragma once

#include <cstdint>

#include "rasterizer/rasterizer.h"

namespace sg::raster {

template <typename S>
struct Projection {
  bool visible = false;  // in front of the near plane, valid footprint, opacity able to reach 1/255
  S u = 0, v = 0;        // projected mean in pixels (pixel centres at +0.5)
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

// Projects Gaussians [begin, begin + count) into out[0, count).
template <typename S>
void ProjectBatch(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians, int begin,
                  int count, Projection<S>* out);

// Chains gradients[k] of Gaussian begin + k (k < count) back to its parameters, writing rows
// begin + k of the full N-row arrays d_means (N x 3), ...; zero where active[k] is 0 or the
// Gaussian was not visible.
template <typename S>
void ProjectBackwardBatch(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians,
                          int begin, int count, const ProjectionGradient<S>* gradients,
                          const uint8_t* active, S* d_means, S* d_log_scales, S* d_rotations,
                          S* d_opacity_logits);

}  // namespace sg::raster
