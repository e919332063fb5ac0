#include "rasterizer/backward.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <vector>

#include "rasterizer/blend_math.h"
#include "rasterizer/rasterizer.h"
#include "rasterizer/simd.h"
#include "rasterizer/tiles.h"

namespace sg::raster {
namespace {

// Per-pixel state of one tile in the backward, swept back to front: transmittance in front of
// the current Gaussian, the upstream depth gradient, the gradient through the final transmittance
// (alpha output minus background, times the final T), and what shows through from behind: the
// blended depth and the blended <values, upstream image gradient> (one number per pixel rather
// than one per channel, since d pixel / d alpha only needs that dot product).
template <typename S>
struct BackwardTile {
  int x0, y0, width;  // width: columns inside the image
  alignas(64) std::array<S, kTilePixels> T, g_final, g_depth, rec_depth, rec_dot;
  alignas(64) std::array<int32_t, kTilePixels> last;
  std::vector<S> lanes;  // dense x kTile: per-lane channel gradient sums of the SIMD form
  // The sampled pixels (bit lx of sampled_rows[ly]) and their upstream gradients of the sparse
  // channels, pixel-major: gathered once per tile from the planar image gradient.
  std::array<uint32_t, kTile> sampled_rows{};
  std::vector<S> sparse_grad;  // pixels x (channels - dense)
};

template <typename S>
struct BackwardInputs {
  const S* grad_image;  // channels x H x W
  bool depth;
  int W, H, channels;
  int dense;  // channels [dense, channels) take gradients at the sampled pixels only
};

// A sampled pixel's share of a pair's sparse channel gradients (weight w times the upstream
// gradients, added to d_values) and its <values, gradients> (returned).
template <typename S>
inline S AddSparseGradients(const S* values, S w, const S* g, int dense, int sparse,
                            S* __restrict d_values) {
  S vg = 0;
  for (int c = 0; c < sparse; ++c) {
    d_values[c] += w * g[c];
    vg += values[dense + c] * g[c];
  }
  return vg;
}

// The scalar form, used in double precision: per pixel of the box that blended the Gaussian, undo
// its blend (T), then chain the pixel's upstream gradients to alpha and on to the 2D mean, conic
// and opacity; channel gradients follow the grads' kPairFields entries.
template <typename S>
void PairGradients(const S* rec, const S* values, const SubRect& box, uint32_t /*used*/,
                   int32_t rank, const BackwardInputs<S>& in, BackwardTile<S>* tile, S* grads) {
  const size_t plane = static_cast<size_t>(in.W) * in.H;
  std::fill_n(grads, kPairFields + in.channels, S(0));
  for (int ly = box.y0; ly <= box.y1; ++ly)
    for (int lx = box.x0; lx <= box.x1; ++lx) {
      const int k = ly * kTile + lx;
      if (rank > tile->last[k]) continue;
      const S dx = (static_cast<S>(tile->x0 + lx) + 0.5f) - rec[kU];
      const S dy = (static_cast<S>(tile->y0 + ly) + 0.5f) - rec[kV];
      const S power = Power(rec[kA], rec[kB], rec[kC], dx, dy);
      if (power > 0) continue;
      const S G = BlendExp(power);
      const S raw_alpha = rec[kOpacity] * G;
      const S alpha = MinOf<S>(raw_alpha, kMaxAlpha);
      if (alpha < kMinAlpha) continue;
      S& T = tile->T[k];
      T /= (1 - alpha);  // transmittance in front of this Gaussian
      const S w = alpha * T;
      const S* gp = in.grad_image + static_cast<size_t>(tile->y0 + ly) * in.W + tile->x0 + lx;
      S vg = 0;
      for (int c = 0; c < in.dense; ++c) {
        grads[kPairFields + c] += w * gp[c * plane];
        vg += values[c] * gp[c * plane];
      }
      const int sparse = in.channels - in.dense;
      if (sparse > 0 && (tile->sampled_rows[ly] >> lx & 1))
        vg += AddSparseGradients(values, w, &tile->sparse_grad[static_cast<size_t>(k) * sparse],
                                 in.dense, sparse, grads + kPairFields + in.dense);
      // d pixel / d alpha: own colour minus what shows through from behind, scaled by T.
      S d_alpha = (vg - tile->rec_dot[k]) * T;
      tile->rec_dot[k] = alpha * vg + (1 - alpha) * tile->rec_dot[k];
      // The background and the alpha output see the final transmittance.
      d_alpha += tile->g_final[k] / (1 - alpha);
      if (in.depth) {
        d_alpha += (rec[kDepth] - tile->rec_depth[k]) * T * tile->g_depth[k];
        tile->rec_depth[k] = alpha * rec[kDepth] + (1 - alpha) * tile->rec_depth[k];
        grads[kGDepth] += w * tile->g_depth[k];
      }
      if (raw_alpha > kMaxAlpha) continue;  // clamped: alpha does not move
      const S d_power = G * (rec[kOpacity] * d_alpha);
      grads[kGOpacity] += G * d_alpha;
      grads[kGu] += d_power * (rec[kA] * dx + rec[kB] * dy);
      grads[kGv] += d_power * (rec[kC] * dy + rec[kB] * dx);
      grads[kGA] += d_power * (-0.5f * dx * dx);
      grads[kGB] += d_power * (-dx * dy);
      grads[kGC] += d_power * (-0.5f * dy * dy);
    }
}

// Columns [0, n) of an image row starting at tile column h; the lanes past the image's right edge
// read zero.
template <typename F>
inline F LoadImageRow(const float* p, int n) {
  constexpr int L = sizeof(F) / sizeof(float);
  if (n >= L) return Load<F>(p);
  F v{};
  if (n > 0) std::memcpy(&v, p, n * sizeof(float));
  return v;
}

// The float form: the scalar form's arithmetic L lanes of a tile row at a time, from tile column
// h (8 lanes when the box spans at most 8 columns, as in the forward). The geometry
// gradients are gathered as moments of d power over the pixel offsets (sum dp, dp dx, dp dy,
// dp dx², dp dx dy, dp dy²), from which the mean's and the conic's gradients follow once per
// pair: six multiply-adds per row instead of five masked products. Lane sums are reduced once
// per pair, in a fixed order. With NC > 0 channels known at compile time (RGB) their per-lane sums
// stay in registers, else they go through tile->lanes.
template <int L, int NC>
__attribute__((always_inline)) inline void PairGradientRows(
    const float* rec, const float* values, const SubRect& box, uint32_t rows, int32_t rank, int h,
    const BackwardInputs<float>& in, BackwardTile<float>* tile, float* grads) {
  using F = typename Row<L>::F;
  using I = typename Row<L>::I;
  const size_t plane = static_cast<size_t>(in.W) * in.H;
  const I columns = Row<L>::kColumns + h;
  const I valid = (columns >= box.x0) & (columns <= box.x1);
  const float A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity], depth = rec[kDepth];
  const F dx = ColumnOffsets<L>(tile->x0 + h, rec[kU]);
  const F Adxdx = A * dx * dx, Bdx = B * dx, dxdx = dx * dx;
  F s0{}, sx{}, sy{}, sxx{}, sxy{}, syy{}, acc_d{};
  F acc_c[NC > 0 ? NC : 1] = {};
  const int channels = NC > 0 ? NC : in.dense;
  const int sparse = in.channels - in.dense;
  float* sparse_sums = grads + kPairFields + in.dense;
  std::fill_n(sparse_sums, sparse, 0.0f);
  const int width = tile->width - h;
  float* lanes = tile->lanes.data();
  if (NC == 0) std::fill_n(lanes, static_cast<size_t>(channels) * L, 0.0f);
  auto row_gradients = [&](int ly, float dy, const I& live, const RowAlpha<F>& a) {
    const int row = ly * kTile + h;
    const I m = live & (a.power <= 0) & (a.alpha >= kMinAlpha);
    if (!Any(m)) return;
    const F inv = 1 / (1 - a.alpha);  // one division for the two uses below
    F T = Load<F>(&tile->T[row]);
    T = m ? T * inv : T;
    Store(&tile->T[row], T);
    const F w = m ? a.alpha * T : F{};
    const float* gp = in.grad_image + static_cast<size_t>(tile->y0 + ly) * in.W + tile->x0 + h;
    F vg{};
    for (int c = 0; c < channels; ++c) {
      const F g = LoadImageRow<F>(gp + c * plane, width);
      if (NC > 0)
        acc_c[NC > 0 ? c : 0] += w * g;
      else
        Store(lanes + c * L, Load<F>(lanes + c * L) + w * g);
      vg += values[c] * g;
    }
    if (sparse > 0)
      for (uint32_t sampled = Bits(m) & tile->sampled_rows[ly] >> h; sampled;
           sampled &= sampled - 1) {
        const int l = __builtin_ctz(sampled);
        vg[l] += AddSparseGradients(values, static_cast<float>(w[l]),
                                    &tile->sparse_grad[static_cast<size_t>(row + l) * sparse],
                                    in.dense, sparse, sparse_sums);
      }
    const F rd = Load<F>(&tile->rec_dot[row]);
    const F am = m ? a.alpha : F{};
    F d_alpha = (vg - rd) * T;
    Store(&tile->rec_dot[row], rd + am * (vg - rd));
    d_alpha += Load<F>(&tile->g_final[row]) * inv;
    if (in.depth) {
      const F gd = Load<F>(&tile->g_depth[row]), rdep = Load<F>(&tile->rec_depth[row]);
      d_alpha += (depth - rdep) * T * gd;
      Store(&tile->rec_depth[row], rdep + am * (depth - rdep));
      acc_d += w * gd;
    }
    const I mg = m & (a.raw <= kMaxAlpha);  // clamped alphas do not move
    const F dp = mg ? a.G * (opacity * d_alpha) : F{};
    s0 += dp;
    sx += dp * dx;
    sxx += dp * dxdx;
    const F dpy = dp * dy;
    sy += dpy;
    sxy += dpy * dx;
    syy += dpy * dy;
  };
  // The lanes of row ly that blended this pair (the row blended it at all, the pixel's last blend
  // is not in front of it).
  auto live_in = [&](int ly) {
    return ly <= box.y1 && (rows >> ly & 1) ? valid & (rank <= Load<I>(&tile->last[ly * kTile + h]))
                                            : I{};
  };
  // Rows in twos, as in the forward; rows where no pixel is live are skipped.
  for (int ly = box.y0; ly <= box.y1; ly += 2) {
    const I live0 = live_in(ly), live1 = live_in(ly + 1);
    const bool first = Any(live0), second = Any(live1);
    if (!first && !second) continue;
    const float dy = (static_cast<float>(tile->y0 + ly) + 0.5f) - rec[kV];
    const float dy1 = (static_cast<float>(tile->y0 + ly + 1) + 0.5f) - rec[kV];
    const RowAlpha<F> a0 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy),
                      a1 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy1);
    if (first) row_gradients(ly, dy, live0, a0);
    if (second) row_gradients(ly + 1, dy1, live1, a1);
  }
  const float S0 = Sum(s0), Sx = Sum(sx), Sy = Sum(sy);
  grads[kGu] = A * Sx + B * Sy;
  grads[kGv] = Cc * Sy + B * Sx;
  grads[kGA] = -0.5f * Sum(sxx);
  grads[kGB] = -Sum(sxy);
  grads[kGC] = -0.5f * Sum(syy);
  grads[kGOpacity] = S0 / opacity;  // sum of G d_alpha; a visible Gaussian's opacity is >= 1/255
  grads[kGDepth] = Sum(acc_d);
  for (int c = 0; c < channels; ++c)
    grads[kPairFields + c] = Sum(NC > 0 ? acc_c[NC > 0 ? c : 0] : Load<F>(lanes + c * L));
}
template <int L>
void PairGradientRowsOf(const float* rec, const float* values, const SubRect& box, uint32_t rows,
                        int32_t rank, int h, const BackwardInputs<float>& in,
                        BackwardTile<float>* tile, float* grads) {
  if (in.dense == 3)
    return PairGradientRows<L, 3>(rec, values, box, rows, rank, h, in, tile, grads);
  PairGradientRows<L, 0>(rec, values, box, rows, rank, h, in, tile, grads);
}
void PairGradients(const float* rec, const float* values, const SubRect& reach, uint32_t used,
                   int32_t rank, const BackwardInputs<float>& in, BackwardTile<float>* tile,
                   float* grads) {
  const uint32_t rows = used & 0xffffu, columns = used >> 16;
  if (rows == 0 || reach.empty()) {
    std::fill_n(grads, kPairFields + in.channels, 0.0f);
    return;
  }
  // The rows and columns the forward blended (within the reach when not tracked).
  SubRect box = reach;
  box.y0 = std::max(box.y0, __builtin_ctz(rows));
  box.y1 = std::min(box.y1, 31 - __builtin_clz(rows));
  box.x0 = std::max(box.x0, __builtin_ctz(columns));
  box.x1 = std::min(box.x1, 31 - __builtin_clz(columns));
  if (box.x1 - box.x0 < 8)
    return PairGradientRowsOf<8>(rec, values, box, rows, rank, std::min(box.x0, 8), in, tile,
                                 grads);
  PairGradientRowsOf<16>(rec, values, box, rows, rank, 0, in, tile, grads);
}

}  // namespace

template <typename S>
void BlendBackward(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians,
                   const BasicRenderOptions<S>& options, const HugeVector<S>& records,
                   const TileBins<S>& bins, const BlendState<S>& state, const S* grad_image,
                   const S* grad_alpha, const S* grad_depth, BackwardSums<S>* sums,
                   HugeVector<S>* d_values, PhaseTimes* times) {
  const S* background = options.background;
  const uint8_t* sampled = options.sampled;
  const int dense_channels = options.dense_channels;
  const std::vector<uint32_t>& tile_ranges = bins.tile_ranges;
  const HugeVector<uint32_t>& pair_gaussian = bins.pair_gaussian;
  const HugeVector<uint32_t>& pair_used = state.pair_used;
  const int N = gaussians.count, C = gaussians.channels, W = camera.width, H = camera.height;
  const TileGrid grid(camera);
  const int tiles = grid.count();
  const uint32_t num_pairs = static_cast<uint32_t>(pair_gaussian.size());
  auto clock = std::chrono::steady_clock::now();
  const BackwardInputs<S> inputs{grad_image, grad_depth != nullptr,       W, H,
                                 C,          sampled ? dense_channels : C};
  const int sparse = C - inputs.dense;
  const int fields = kPairFields + C;  // per pair: its gradients, then its channel gradients

  // Fills the records of tile t's pairs up to the last one some pixel blended (their count goes
  // to blended[t]; the pairs behind get no gradient).
  std::vector<uint32_t>& blended = sums->blended;
  blended.assign(static_cast<size_t>(tiles), 0);
  auto backward_tile = [&](int t, S* tile_records) {
    const uint32_t begin = tile_ranges[t], end = tile_ranges[t + 1];
    if (begin == end) return;
    BackwardTile<S> tile;
    tile.x0 = (t % grid.cols) * kTile;
    tile.y0 = (t / grid.cols) * kTile;
    tile.width = std::min(kTile, W - tile.x0);
    tile.lanes.resize(static_cast<size_t>(inputs.dense) * kTile);
    if (sparse > 0) {
      tile.sparse_grad.resize(static_cast<size_t>(sparse) * kTilePixels);
      tile.sampled_rows = SampledRows(sampled, W, H, tile.x0, tile.y0);
    }
    int32_t max_last = 0;
    for (int k = 0; k < kTilePixels; ++k) {
      const int x = tile.x0 + k % kTile, y = tile.y0 + k / kTile;
      const bool inside = x < W && y < H;
      const size_t pixel = static_cast<size_t>(y) * W + x;
      tile.last[k] = inside ? static_cast<int32_t>(state.last_contributor[pixel]) : 0;
      max_last = std::max(max_last, tile.last[k]);
      tile.T[k] = inside ? state.final_transmittance[pixel] : 1.0f;
      tile.g_depth[k] = inside && grad_depth ? grad_depth[pixel] : 0.0f;
      tile.rec_depth[k] = tile.rec_dot[k] = 0;
      const bool sampled_pixel = tile.sampled_rows[k / kTile] >> (k % kTile) & 1;
      if (sampled_pixel) {
        for (int c = 0; c < sparse; ++c)
          tile.sparse_grad[static_cast<size_t>(k) * sparse + c] =
              grad_image[static_cast<size_t>(inputs.dense + c) * W * H + pixel];
      }
      S bg_dot = 0;
      if (background && inside)
        for (int c = 0; c < (sampled_pixel || sparse == 0 ? C : inputs.dense); ++c)
          bg_dot += background[c] * grad_image[static_cast<size_t>(c) * W * H + pixel];
      tile.g_final[k] = (-bg_dot + (inside && grad_alpha ? grad_alpha[pixel] : S(0))) * tile.T[k];
    }
    blended[t] = static_cast<uint32_t>(max_last);
    // Back to front over the pairs that some pixel of the tile blended.
    for (uint32_t j = begin + max_last; j-- > begin;) {
      if (j >= begin + kPrefetch) {
        const uint32_t ahead = pair_gaussian[j - kPrefetch];
        Prefetch(&records[static_cast<size_t>(ahead) * kFields],
                 gaussians.values + static_cast<size_t>(ahead) * C);
      }
      if ((pair_used[j] & 0xffffu) == 0) continue;  // blended nothing: no record (the sums skip it)
      const uint32_t g = pair_gaussian[j];
      const S* rec = &records[static_cast<size_t>(g) * kFields];
      PairGradients(rec, gaussians.values + static_cast<size_t>(g) * C,
                    Reach(rec, tile.x0, tile.y0), pair_used[j], static_cast<int32_t>(j - begin + 1),
                    inputs, &tile, tile_records + static_cast<size_t>(j - begin) * fields);
    }
  };

  // Pair records are made for a window of consecutive tiles at a time (within a memory budget, at
  // least one tile), tiles in parallel, then added to per-Gaussian sums pair by pair in tile
  // order: the sums do not depend on the threads or the windows.
  constexpr size_t kWindowBytesPerPair = 40;
  const size_t window_pairs = std::max<size_t>(
      1, kWindowBytesPerPair * num_pairs / (static_cast<size_t>(fields) * sizeof(S)));
  HugeVector<S>& geometry = sums->geometry;
  HugeVector<S>& pair_records = sums->pair_records;
  HugeVector<S>& value_sums = *d_values;
  // The sums of the Gaussians in depth order are cleared by their first window, the others' are
  // neither read nor cleared (their value gradients are zeroed at the end).
  geometry.resize(static_cast<size_t>(N) * kPairFields);
  const TileBins<S>& w = bins;
  HugeVector<uint32_t>& consumed = sums->consumed;
  consumed.assign(static_cast<size_t>(w.sorted), 0);
  value_sums.resize(static_cast<size_t>(N) * C);
  for (int t0 = 0; t0 < tiles;) {
    int t1 = t0 + 1;
    while (t1 < tiles && tile_ranges[t1 + 1] - tile_ranges[t0] <= window_pairs) ++t1;
    const uint32_t p0 = tile_ranges[t0], p1 = tile_ranges[t1];
    pair_records.resize(static_cast<size_t>(p1 - p0) * fields);
    tbb::parallel_for(t0, t1, [&](int t) {
      backward_tile(t, pair_records.data() + static_cast<size_t>(tile_ranges[t] - p0) * fields);
    });
    times->blend += Lap(&clock);
    // Each Gaussian adds the records of its pairs in this window, in the order of its tile list
    // (= pair order), walked per binning block: the sums do not depend on the threads.
    tbb::parallel_for(0, w.blocks, [&](int b) {
      const uint32_t* tile_of = w.tiles_of_block[b].data();
      const uint32_t* pair_of = w.pairs_of_block[b].data();
      const uint32_t listed = static_cast<uint32_t>(w.tiles_of_block[b].size());
      uint32_t at = 0;  // the block's list position of Gaussian k's first pair
      const int k_end = std::min(w.sorted, (b + 1) * w.block_size);
      for (int k = b * w.block_size; k < k_end; ++k) {
        // The sums and records are scattered in memory: ask for those a few steps ahead.
        if (k + kPrefetch < k_end) {
          __builtin_prefetch(&geometry[static_cast<size_t>(w.order[k + kPrefetch]) * kPairFields]);
          __builtin_prefetch(&value_sums[static_cast<size_t>(w.order[k + kPrefetch]) * C]);
        }
        const uint32_t end = at + w.tile_count[k];
        S* geometry_sum = &geometry[static_cast<size_t>(w.order[k]) * kPairFields];
        S* value_sum = &value_sums[static_cast<size_t>(w.order[k]) * C];
        if (t0 == 0) {
          std::fill_n(geometry_sum, kPairFields, S(0));
          std::fill_n(value_sum, C, S(0));
        }
        uint32_t q = at + consumed[k];
        for (; q < end && pair_of[q] < p1; ++q) {
          if (q + 2 * kPrefetch < listed) {
            const uint32_t ahead = pair_of[q + 2 * kPrefetch];
            if (ahead >= p0 && ahead < p1)
              __builtin_prefetch(&pair_records[static_cast<size_t>(ahead - p0) * fields]);
          }
          const uint32_t t = tile_of[q], j = pair_of[q];
          // Behind the tile's last blend, or blending no pixel: no record.
          if (j >= tile_ranges[t] + blended[t] || (pair_used[j] & 0xffffu) == 0) continue;
          const S* rec = &pair_records[static_cast<size_t>(j - p0) * fields];
          for (int f = 0; f < kPairFields; ++f) geometry_sum[f] += rec[f];
          for (int c = 0; c < C; ++c) value_sum[c] += rec[kPairFields + c];
        }
        consumed[k] = q - at;
        at = end;
      }
    });
    t0 = t1;
    times->sum += Lap(&clock);
  }
}

template void BlendBackward(const RasterCamera&, const BasicGaussianInputs<float>&,
                            const BasicRenderOptions<float>&, const HugeVector<float>&,
                            const TileBins<float>&, const BlendState<float>&, const float*,
                            const float*, const float*, BackwardSums<float>*, HugeVector<float>*,
                            PhaseTimes*);
template void BlendBackward(const RasterCamera&, const BasicGaussianInputs<double>&,
                            const BasicRenderOptions<double>&, const HugeVector<double>&,
                            const TileBins<double>&, const BlendState<double>&, const double*,
                            const double*, const double*, BackwardSums<double>*,
                            HugeVector<double>*, PhaseTimes*);

}  // namespace sg::raster
