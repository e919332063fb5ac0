// What tile binning, the forward blend and its backward share: the tile grid, the per-Gaussian
// projection record, the pixels of a tile that a record reaches, and a record's alpha over a row of
// pixels (one definition, so that the forward and the backward make the same decisions).
#pragma once

#if defined(__SSE4_1__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "rasterizer/blend_math.h"
#include "rasterizer/rasterizer.h"
#include "rasterizer/simd.h"

namespace sg::raster {

constexpr int kTile = 16;  // BasicRasterizer<S>::kTileSize
constexpr int kTilePixels = kTile * kTile;
static_assert(sizeof(vf) == kTile * sizeof(float) && 2 * sizeof(v8f) == sizeof(vf),
              "a row is one 16-lane vector, a half row one 8-lane vector");

// Per-Gaussian record of the forward kept for the per-tile passes.
// kOpacity is 0 for Gaussians that are not visible (a visible one's is at least 1/255); kExtent2
// is the Mahalanobis radius² where alpha can reach 1/255.
enum Field { kU, kV, kA, kB, kC, kOpacity, kDepth, kHalfWidth, kHalfHeight, kExtent2, kFields };

struct TileGrid {
  int cols, rows;
  explicit TileGrid(const RasterCamera& c)
      : cols((c.width + kTile - 1) / kTile), rows((c.height + kTile - 1) / kTile) {}
  int count() const { return cols * rows; }
};

// The pixels of a tile (local columns and rows, inclusive) that a Gaussian's extent reaches.
struct SubRect {
  int x0, x1, y0, y1;
  bool empty() const { return x0 > x1 || y0 > y1; }
};
template <typename S>
inline SubRect Reach(const S* rec, int tile_x0, int tile_y0) {
#if defined(__SSE4_1__)
  if constexpr (std::is_same_v<S, float>) {
    // The four bounds in the lanes of one register, without branches (std::clamp's mispredict on
    // every other pair): lanes x lo, x hi, y lo, y hi; ceil(t) = -floor(-t) on the lo lanes.
    const __m128 sign = _mm_setr_ps(-1, 1, -1, 1);
    const float u = rec[kU], v = rec[kV], hw = rec[kHalfWidth], hh = rec[kHalfHeight];
    const __m128 edge = _mm_sub_ps(_mm_setr_ps(u - hw, u + hw, v - hh, v + hh), _mm_set1_ps(0.5f));
    const __m128 origin = _mm_cvtepi32_ps(_mm_setr_epi32(tile_x0, tile_x0, tile_y0, tile_y0));
    const __m128 local = _mm_sub_ps(_mm_mul_ps(_mm_floor_ps(_mm_mul_ps(edge, sign)), sign), origin);
    const __m128 lo = _mm_setr_ps(0, -1, 0, -1),
                 hi = _mm_setr_ps(kTile, kTile - 1, kTile, kTile - 1);
    const __m128i bounds = _mm_cvttps_epi32(_mm_min_ps(_mm_max_ps(local, lo), hi));
    return {_mm_cvtsi128_si32(bounds), _mm_extract_epi32(bounds, 1), _mm_extract_epi32(bounds, 2),
            _mm_extract_epi32(bounds, 3)};
  }
#endif
  auto lo = [](S edge, int origin) {
    return static_cast<int>(std::clamp<S>(std::ceil(edge - S(0.5)) - origin, S(0), S(kTile)));
  };
  auto hi = [](S edge, int origin) {
    return static_cast<int>(std::clamp<S>(std::floor(edge - S(0.5)) - origin, S(-1), S(kTile - 1)));
  };
  return {lo(rec[kU] - rec[kHalfWidth], tile_x0), hi(rec[kU] + rec[kHalfWidth], tile_x0),
          lo(rec[kV] - rec[kHalfHeight], tile_y0), hi(rec[kV] + rec[kHalfHeight], tile_y0)};
}

// Per row ly of the tile at (x0, y0): bit lx set when pixel (x0 + lx, y0 + ly) is in the image and
// sampled (RenderOptions::sampled, H x W, non-zero).
inline std::array<uint32_t, kTile> SampledRows(const uint8_t* sampled, int W, int H, int x0,
                                               int y0) {
  std::array<uint32_t, kTile> rows{};
  for (int ly = 0; ly < kTile && y0 + ly < H; ++ly)
    for (int lx = 0; lx < kTile && x0 + lx < W; ++lx)
      rows[ly] |= uint32_t{sampled[static_cast<size_t>(y0 + ly) * W + x0 + lx] != 0} << lx;
  return rows;
}

// A tile's pairs visit Gaussians in depth order, i.e. scattered in memory: the pair loops ask
// for the records of the Gaussian kPrefetch pairs ahead while they work on the current one.
constexpr int kPrefetch = 8;
template <typename S>
inline void Prefetch(const S* rec, const S* values) {
  __builtin_prefetch(rec);
  __builtin_prefetch(rec + kFields - 1);
  __builtin_prefetch(values);
}

// The float pixel loops take whole tile rows with the columns outside the pair's box masked off:
// per Gaussian-tile pair only ~35 pixels are evaluated, so this keeps the per-pair bookkeeping
// small. Boxes within 8 columns (mostly footprints clipped at a tile's side) use rows of 8 lanes
// from the box's first column (at most 8), which cost half as much where 512-bit operations run as
// two 256-bit ones; a lane computes the same bits either way, so the forward and the backward may
// choose differently.

// Pixel centres of L columns starting at image column x0, minus the mean.
template <int L>
inline typename Row<L>::F ColumnOffsets(int x0, float u) {
  using F = typename Row<L>::F;
  return (__builtin_convertvector(Row<L>::kColumns + x0, F) + 0.5f) - u;
}

// A Gaussian's alpha at the pixels of a row (power, its exp G, and alpha before and after the
// clamp): one definition for the forward and the backward, so that both make the same decisions.
template <typename F>
struct RowAlpha {
  F power, G, raw, alpha;
};
template <typename F>
inline RowAlpha<F> AlphaAt(const F& Adxdx, const F& Bdx, float C, float opacity, float dy) {
  RowAlpha<F> a;
  a.power = -0.5f * (Adxdx + C * dy * dy) - Bdx * dy;
  a.G = FastExpV(a.power);
  a.raw = opacity * a.G;
  a.alpha = a.raw < kMaxAlpha ? a.raw : F{} + kMaxAlpha;
  return a;
}

// Milliseconds since `since`, which moves to now: consecutive calls time consecutive phases.
inline double Lap(std::chrono::steady_clock::time_point* since) {
  const auto now = std::chrono::steady_clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - *since).count();
  *since = now;
  return ms;
}

}  // namespace sg::raster
