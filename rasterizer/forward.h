// The forward blend: per tile, its pairs front to back over the tile's pixels (3DGS: alpha clamped
// at 0.99, contributions below 1/255 skipped, a pixel stops before its transmittance would fall
// below 1e-4); and a replay of the same arithmetic that lists every pixel's contributions.
#pragma once

#include <cstdint>

#include "rasterizer/binning.h"
#include "rasterizer/huge_pages.h"

namespace sg::raster {

struct RasterCamera;
template <typename S>
struct BasicGaussianInputs;
template <typename S>
struct BasicRenderOptions;
template <typename S>
struct BasicRenderOutput;
template <typename S>
struct BasicPixelContributions;

// What the forward blend leaves for its backward.
template <typename S>
struct BlendState {
  HugeVector<S> final_transmittance;      // per pixel
  HugeVector<uint32_t> last_contributor;  // per pixel: index past the last pair it blended
  // Per pair, what it blended: bit ly (< 16) when it blended some pixel of tile row ly, bit 16 + lx
  // when some pixel of tile column lx (all bits when not tracked, in double precision). Exactly
  // these pixels get gradients (they are the ones whose last blend is at or behind the pair, with
  // alpha >= 1/255), so the backward skips the other rows without evaluating them and narrows the
  // box to these columns.
  HugeVector<uint32_t> pair_used;
};

// Blends the pairs of `bins` (records: the projection records of the Gaussians, rasterizer/tiles.h)
// into `output`, each tile writing only its own pixels. Returns the pixel-Gaussian evaluations.
template <typename S>
int64_t BlendForward(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians,
                     const BasicRenderOptions<S>& options, const HugeVector<S>& records,
                     const TileBins<S>& bins, BasicRenderOutput<S>* output, BlendState<S>* state);

// Replays BlendForward's blending (the same operations in the same order, so the same weights) and
// lists every pixel's contributions.
template <typename S>
void ListContributions(const RasterCamera& camera, const HugeVector<S>& records,
                       const TileBins<S>& bins, BasicPixelContributions<S>* out);

}  // namespace sg::raster
