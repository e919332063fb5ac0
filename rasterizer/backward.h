// The backward of the blend: per Gaussian-tile pair, back to front over the pixels it blended, the
// gradients of the loss with respect to the pair's 2D mean, conic, opacity, depth and channel
// values; then their per-Gaussian sums, in an order that does not depend on the threads.
#pragma once

#include <cstdint>
#include <vector>

#include "rasterizer/binning.h"
#include "rasterizer/forward.h"
#include "rasterizer/huge_pages.h"

namespace sg::raster {

struct RasterCamera;
struct PhaseTimes;
template <typename S>
struct BasicGaussianInputs;
template <typename S>
struct BasicRenderOptions;

// Gradients of one Gaussian-tile pair, and of one Gaussian summed over its pairs.
enum PairField { kGu, kGv, kGA, kGB, kGC, kGOpacity, kGDepth, kPairFields };

template <typename S>
struct BackwardSums {
  // Per Gaussian: its kPairFields sums. Only the rows of bins.order are written; the others hold
  // whatever was there before.
  HugeVector<S> geometry;
  // Working buffers, kept between calls so that repeated renders reuse their pages.
  HugeVector<S> pair_records;     // per pair of a window of tiles: its gradients, then its values'
  HugeVector<uint32_t> consumed;  // per sorted Gaussian: pairs summed so far
  std::vector<uint32_t> blended;  // per tile: pairs some pixel blended
};

// Chains the upstream gradients of the last BlendForward's outputs (grad_image: channels x H x W;
// grad_alpha and grad_depth H x W or null) to its pairs and sums them per Gaussian into
// sums->geometry and d_values (N x channels; rows of Gaussians outside bins.order are not
// written). `options` are the forward's (background, sampled pixels). Adds the phases' times to
// times->blend and times->sum.
template <typename S>
void BlendBackward(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians,
                   const BasicRenderOptions<S>& options, const HugeVector<S>& records,
                   const TileBins<S>& bins, const BlendState<S>& state, const S* grad_image,
                   const S* grad_alpha, const S* grad_depth, BackwardSums<S>* sums,
                   HugeVector<S>* d_values, PhaseTimes* times);

}  // namespace sg::raster
