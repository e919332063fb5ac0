// CPU tile-based EWA splatting of 3D Gaussians (the 3DGS rasterizer's conventions): forward
// rendering of any number of channels with alpha and depth, and the analytic backward.
// Plain functions on float arrays: no Ceres, no I/O. The stages, as gsplat separates them:
// projection.h (EWA projection and its backward), binning.h (depth sort and Gaussian-tile pairs),
// forward.h (blending) and backward.h; BasicRasterizer runs them and keeps their state.
#pragma once

#include <cstdint>
#include <vector>

#include "rasterizer/backward.h"
#include "rasterizer/binning.h"
#include "rasterizer/forward.h"
#include "rasterizer/huge_pages.h"

namespace sg::raster {

// Pinhole camera with a world-to-camera pose, OpenCV axes (x right, y down, z forward); pixel
// (i, j) is centred at (i + 0.5, j + 0.5).
struct RasterCamera {
  int width = 0, height = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  float R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major, x_cam = R x_world + t
  float t[3] = {0, 0, 0};
  float near_plane = 0.2f;  // Gaussians with camera z at or below are culled (3DGS)
};

// Everything is templated on the scalar: float is the training path; double exists so that
// Ceres' numeric gradient checks can probe with tiny steps.

// Per-Gaussian inputs, N rows each. Channel values are final (colour after SH evaluation, or a
// feature field); the rasterizer blends them.
template <typename S>
struct BasicGaussianInputs {
  int count = 0;
  int channels = 3;
  const S* means = nullptr;           // N x 3, world
  const S* log_scales = nullptr;      // N x 3
  const S* rotations = nullptr;       // N x 4 quaternions (w, x, y, z), normalised inside
  const S* opacity_logits = nullptr;  // N, opacity = sigmoid
  const S* values = nullptr;          // N x channels
};

template <typename S>
struct BasicRenderOptions {
  const S* background = nullptr;  // `channels` values added with the final transmittance
  bool depth = false;             // also render the alpha-blended camera z
  // With `sampled` (H x W), the channels from `dense_channels` on are blended only at the pixels
  // with sampled[p] != 0 and read 0 elsewhere, and the backward takes their upstream gradients
  // there only: a loss that reads feature maps at a sample of the pixels (the contrastive losses
  // at high resolution) pays for blending those channels at the sample alone.
  const uint8_t* sampled = nullptr;
  int dense_channels = 0;
};

// Planar outputs: image is channels x H x W; alpha and depth H x W.
template <typename S>
struct BasicRenderOutput {
  std::vector<S> image, alpha, depth;
};

template <typename S>
struct BasicGaussianGradients {
  HugeVector<S> means, log_scales, rotations, opacity_logits, values;  // same shapes as inputs
  // |d loss / d projected 2D mean| per Gaussian in normalised device coordinates (pixel gradient
  // times W/2 and H/2): the view-space gradient 3DGS densification compares with 0.0002.
  HugeVector<S> mean2d_norm;
};

// Wall-clock milliseconds of the phases of one Forward or Backward, for benchmarks.
struct PhaseTimes {
  double project = 0;  // forward: projection; backward: chaining to the 3D parameters
  double sort = 0;     // forward: depth sort of the visible Gaussians
  double bin = 0;      // forward: Gaussian-tile pairs
  double blend = 0;    // forward: blending; backward: the per-pair pixel sweeps
  double sum = 0;      // backward: per-Gaussian sums of the pairs' gradients
};

// Counts of the last forward and the phase times of the last forward and backward, for
// benchmarks and tests.
struct RenderStats {
  int64_t visible_gaussians = 0;  // reaching at least one tile
  int64_t tile_pairs = 0;         // Gaussian-tile pairs after binning
  int64_t evaluations = 0;        // pixel-Gaussian evaluations of the forward
  PhaseTimes forward, backward;
};

// Per pixel of a forward, the Gaussians it blended front to back and their blend weights
// w = alpha T (what the pixel's channels sum: value = sum w_g value_g + T_final background), in
// compressed rows: pixel p (= y W + x) owns entries [offsets[p], offsets[p + 1]).
template <typename S>
struct BasicPixelContributions {
  int width = 0, height = 0;
  std::vector<uint64_t> offsets;  // H W + 1
  std::vector<uint32_t> gaussian;
  std::vector<S> weight;
};

// Holds the state of one forward (projection, tile lists, final transmittance) for its backward.
// Results are bit-identical whatever the number of threads.
template <typename S>
class BasicRasterizer {
 public:
  static constexpr int kTileSize = 16;
  using GaussianInputs = BasicGaussianInputs<S>;
  using RenderOptions = BasicRenderOptions<S>;
  using RenderOutput = BasicRenderOutput<S>;
  using GaussianGradients = BasicGaussianGradients<S>;

  void Forward(const RasterCamera& camera, const GaussianInputs& gaussians,
               const RenderOptions& options, RenderOutput* output);
  // Gradients of a loss given its gradients with respect to the outputs of the last Forward
  // (grad_alpha and grad_depth may be null). The inputs of that Forward must still be alive.
  void Backward(const S* grad_image, const S* grad_alpha, const S* grad_depth,
                GaussianGradients* gradients);

  // Replays the last Forward's blending (same arithmetic, so the same weights) and lists every
  // pixel's contributions. The inputs of that Forward must still be alive.
  void Contributions(BasicPixelContributions<S>* out) const;

  const RenderStats& stats() const { return stats_; }
  // Per Gaussian of the last Forward: 1 when it reached at least one tile (3DGS's radii > 0).
  const std::vector<uint8_t>& visible() const { return visible_; }

 private:
  RasterCamera camera_;
  GaussianInputs gaussians_;
  RenderOptions options_;
  RenderStats stats_;
  std::vector<uint8_t> visible_;
  // The stages' state, kept between calls so that repeated renders reuse their pages instead of
  // faulting in megabytes anew.
  HugeVector<S> projected_;  // per Gaussian: its projection record (rasterizer/tiles.h)
  TileBins<S> bins_;         // rasterizer/binning.h
  BlendState<S> blend_;      // rasterizer/forward.h
  BackwardSums<S> sums_;     // rasterizer/backward.h
};

extern template class BasicRasterizer<float>;
extern template class BasicRasterizer<double>;

using GaussianInputs = BasicGaussianInputs<float>;
using RenderOptions = BasicRenderOptions<float>;
using RenderOutput = BasicRenderOutput<float>;
using GaussianGradients = BasicGaussianGradients<float>;
using PixelContributions = BasicPixelContributions<float>;
using Rasterizer = BasicRasterizer<float>;

}  // namespace sg::raster
