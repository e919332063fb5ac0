#include "rasterizer/rasterizer.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "rasterizer/backward.h"
#include "rasterizer/binning.h"
#include "rasterizer/forward.h"
#include "rasterizer/projection.h"
#include "rasterizer/tiles.h"

namespace sg::raster {

template <typename S>
void BasicRasterizer<S>::Forward(const RasterCamera& camera, const GaussianInputs& gaussians,
                                 const RenderOptions& options, RenderOutput* output) {
  if (camera.width <= 0 || camera.height <= 0) throw std::invalid_argument("empty image");
  if (gaussians.channels <= 0) throw std::invalid_argument("no channels");
  if (options.sampled &&
      (options.dense_channels < 0 || options.dense_channels > gaussians.channels))
    throw std::invalid_argument("dense_channels outside [0, channels]");
  camera_ = camera;
  gaussians_ = gaussians;
  options_ = options;
  const int N = gaussians.count;
  auto clock = std::chrono::steady_clock::now();
  PhaseTimes times;
  // 1. Project every Gaussian (independent, parallel) into its record.
  projected_.resize(static_cast<size_t>(N) * kFields);  // every record is written below
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 1024), [&](const tbb::blocked_range<int>& r) {
    constexpr int kBatch = 64;
    std::array<Projection<S>, kBatch> batch;
    for (int i0 = r.begin(); i0 < r.end(); i0 += kBatch) {
      const int count = std::min(kBatch, r.end() - i0);
      ProjectBatch(camera, gaussians, i0, count, batch.data());
      for (int k = 0; k < count; ++k) {
        const Projection<S>& p = batch[k];
        S* rec = &projected_[static_cast<size_t>(i0 + k) * kFields];
        rec[kU] = p.u;
        rec[kV] = p.v;
        rec[kA] = p.conic[0];
        rec[kB] = p.conic[1];
        rec[kC] = p.conic[2];
        rec[kOpacity] = p.visible ? p.opacity : 0.0f;
        rec[kDepth] = p.depth;
        rec[kHalfWidth] = p.half_width;
        rec[kHalfHeight] = p.half_height;
        rec[kExtent2] = p.extent2;
      }
    }
  });

  times.project = Lap(&clock);
  // 2. Bin into tiles: the visible Gaussians in depth order, then their Gaussian-tile pairs.
  SortVisibleByDepth(projected_, N, &bins_.order, &bins_.sort_items, &bins_.sort_next);
  times.sort = Lap(&clock);
  BinTiles(camera, projected_, N, &bins_, &visible_);
  times.bin = Lap(&clock);
  // 3. Blend front to back, tile by tile.
  const int64_t evaluations =
      BlendForward(camera, gaussians, options, projected_, bins_, output, &blend_);

  stats_ = RenderStats{};
  stats_.visible_gaussians = std::count(visible_.begin(), visible_.end(), uint8_t{1});
  stats_.tile_pairs = static_cast<int64_t>(bins_.pair_gaussian.size());
  stats_.evaluations = evaluations;
  times.blend = Lap(&clock);
  stats_.forward = times;
}

template <typename S>
void BasicRasterizer<S>::Backward(const S* grad_image, const S* grad_alpha, const S* grad_depth,
                                  GaussianGradients* out) {
  const RasterCamera& camera = camera_;
  const GaussianInputs& gaussians = gaussians_;
  const int N = gaussians.count, C = gaussians.channels, W = camera.width, H = camera.height;
  PhaseTimes& times = stats_.backward;
  times = PhaseTimes{};
  // 1. Per pair, its gradients, summed per Gaussian.
  BlendBackward(camera, gaussians, options_, projected_, bins_, blend_, grad_image, grad_alpha,
                grad_depth, &sums_, &out->values, &times);
  auto clock = std::chrono::steady_clock::now();
  const HugeVector<S>& geometry = sums_.geometry;

  // 2. Chain to the 3D parameters through the projection. Every row is written below.
  out->means.resize(static_cast<size_t>(N) * 3);
  out->log_scales.resize(static_cast<size_t>(N) * 3);
  out->rotations.resize(static_cast<size_t>(N) * 4);
  out->opacity_logits.resize(static_cast<size_t>(N));
  out->mean2d_norm.resize(static_cast<size_t>(N));
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 256), [&](const tbb::blocked_range<int>& r) {
    constexpr int kBatch = 64;
    std::array<ProjectionGradient<S>, kBatch> batch;
    for (int i0 = r.begin(); i0 < r.end(); i0 += kBatch) {
      const int count = std::min(kBatch, r.end() - i0);
      for (int k = 0; k < count; ++k) {
        const int i = i0 + k;
        const S* p = &geometry[static_cast<size_t>(i) * kPairFields];
        ProjectionGradient<S>& pg = batch[k];
        pg.u = p[kGu];
        pg.v = p[kGv];
        pg.conic[0] = p[kGA];
        pg.conic[1] = p[kGB];
        pg.conic[2] = p[kGC];
        pg.opacity = p[kGOpacity];
        pg.depth = p[kGDepth];
        const S gx = pg.u * S(0.5 * W), gy = pg.v * S(0.5 * H);  // d pixel / d ndc = size / 2
        out->mean2d_norm[i] = visible_[i] ? std::sqrt(gx * gx + gy * gy) : S(0);
        if (!visible_[i]) std::fill_n(&out->values[static_cast<size_t>(i) * C], C, S(0));
      }
      ProjectBackwardBatch(camera, gaussians, i0, count, batch.data(), &visible_[i0],
                           out->means.data(), out->log_scales.data(), out->rotations.data(),
                           out->opacity_logits.data());
    }
  });

  times.project = Lap(&clock);
}

template <typename S>
void BasicRasterizer<S>::Contributions(BasicPixelContributions<S>* out) const {
  ListContributions(camera_, projected_, bins_, out);
}

template class BasicRasterizer<float>;
template class BasicRasterizer<double>;

}  // namespace sg::raster
