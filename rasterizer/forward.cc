#include "rasterizer/forward.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <numeric>
#include <vector>

#include "rasterizer/blend_math.h"
#include "rasterizer/rasterizer.h"
#include "rasterizer/simd.h"
#include "rasterizer/tiles.h"

namespace sg::raster {
namespace {

// BlendState::pair_used of a pair whose blended rows and columns are not tracked.
constexpr uint32_t kAllUsed = 0xffffffffu;

// Blends one Gaussian into pixels [x_begin, x_end) of one image row (pixel columns x, stored at
// T[x - x_begin] ...): the scalar form, used in double precision.
// Returns the number of pixels blended; adds the pixels that stopped to *stopped.
template <typename S>
inline int32_t BlendRow(int x_begin, int x_end, S dy, S u, S A, S B, S C, S opacity, int32_t rank,
                        S* __restrict T, S* __restrict w, int32_t* __restrict last,
                        int32_t* __restrict done, int32_t* stopped) {
  int32_t blended = 0, stops = 0;
  for (int i = 0; i < x_end - x_begin; ++i) {
    const S dx = (static_cast<S>(x_begin + i) + 0.5f) - u;
    const S power = Power(A, B, C, dx, dy);
    const S alpha = MinOf<S>(opacity * BlendExp(power), kMaxAlpha);
    const int32_t live = (done[i] == 0) & (power <= 0) & (alpha >= kMinAlpha);
    const S next_T = T[i] * (1 - alpha);
    const int32_t stop = live & (next_T < kMinTransmittance);
    const int32_t use = live & !stop;
    w[i] = use ? alpha * T[i] : 0.0f;
    T[i] = use ? next_T : T[i];
    last[i] = use ? rank : last[i];
    done[i] |= stop;
    blended += use;
    stops += stop;
  }
  *stopped += stops;
  return blended;
}

// Per-pixel state of one tile in the forward: transmittance, index past the last Gaussian
// blended, a stop flag (int, for the SIMD masks), and the blended channels and depth.
template <typename S>
struct ForwardTile {
  int x0, y0;
  // Channels [0, dense) blend everywhere, the next `sparse` only at the sampled pixels: bit lx of
  // sampled_rows[ly].
  int dense, sparse;
  std::array<uint32_t, kTile> sampled_rows{};
  alignas(64) std::array<S, kTilePixels> T, depth;
  alignas(64) std::array<int32_t, kTilePixels> last, done;
  std::vector<S> acc;         // dense x pixels
  std::vector<S> sparse_acc;  // pixels x sparse (pixel-major: a sampled pixel's channels in a run)
};

// Adds a Gaussian's sparse channel values times the weight of one sampled pixel.
template <typename S>
inline void AddSparse(const S* values, S w, int dense, int sparse, S* __restrict acc) {
  for (int c = 0; c < sparse; ++c) acc[c] += values[dense + c] * w;
}

// Blends one Gaussian (projection record `rec`, channel values `values`) into the pixels `box` of
// a tile, adding its values and depth times the blend weights; returns how many pixels stopped.
// The scalar form, used in double precision.
template <typename S>
int BlendBox(const S* rec, const S* values, bool depth, const SubRect& box, int32_t rank,
             ForwardTile<S>* tile, uint32_t* used) {
  *used = kAllUsed;  // not tracked: the backward takes the whole box
  int32_t stopped = 0;
  const int n = box.x1 - box.x0 + 1;
  for (int ly = box.y0; ly <= box.y1; ++ly) {
    const S dy = (static_cast<S>(tile->y0 + ly) + 0.5f) - rec[kV];
    const int at = ly * kTile + box.x0;
    S w[kTile];
    const int blended =
        BlendRow(tile->x0 + box.x0, tile->x0 + box.x1 + 1, dy, rec[kU], rec[kA], rec[kB], rec[kC],
                 rec[kOpacity], rank, &tile->T[at], w, &tile->last[at], &tile->done[at], &stopped);
    if (blended == 0) continue;
    for (int c = 0; c < tile->dense; ++c) {
      S* a = &tile->acc[static_cast<size_t>(c) * kTilePixels + at];
      for (int i = 0; i < n; ++i) a[i] += values[c] * w[i];
    }
    if (tile->sparse > 0)
      for (int i = 0; i < n; ++i)
        if (w[i] != 0 && (tile->sampled_rows[ly] >> (box.x0 + i) & 1))
          AddSparse(values, w[i], tile->dense, tile->sparse,
                    &tile->sparse_acc[static_cast<size_t>(at + i) * tile->sparse]);
    if (depth)
      for (int i = 0; i < n; ++i) tile->depth[at + i] += rec[kDepth] * w[i];
  }
  return stopped;
}

// The float form: the same operations in the same order as BlendRow and FastExp, so the
// backward's recomputation of each alpha agrees bit for bit. L lanes from tile column h.
template <int L>
__attribute__((always_inline)) inline int BlendBoxRows(const float* rec, const float* values,
                                                       bool depth, const SubRect& box, int32_t rank,
                                                       int h, ForwardTile<float>* tile,
                                                       uint32_t* used) {
  using F = typename Row<L>::F;
  using I = typename Row<L>::I;
  const I columns = Row<L>::kColumns + h;
  const I valid = (columns >= box.x0) & (columns <= box.x1);
  const float A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity];
  const F dx = ColumnOffsets<L>(tile->x0 + h, rec[kU]);
  const F Adxdx = A * dx * dx, Bdx = B * dx;
  int stopped = 0;
  uint32_t rows_used = 0;
  I columns_used{};
  auto blend_row = [&](int ly, const RowAlpha<F>& a) {
    const int row = ly * kTile + h;
    F T = Load<F>(&tile->T[row]);
    I done = Load<I>(&tile->done[row]);
    const I live = valid & (done == 0) & (a.power <= 0) & (a.alpha >= kMinAlpha);
    const F next_T = T * (1 - a.alpha);
    const I stop = live & (next_T < kMinTransmittance);
    const I use = live & ~stop;
    // No data-dependent branches: masked updates cost less than mispredicted skips.
    stopped += Count(stop);
    Store(&tile->done[row], done | (stop & 1));
    rows_used |= uint32_t{Any(use)} << ly;
    columns_used |= use;
    const F w = use ? a.alpha * T : F{};
    Store(&tile->T[row], use ? next_T : T);
    Store(&tile->last[row], use ? I{} + rank : Load<I>(&tile->last[row]));
    // The weights stay in registers: channel accumulation fused into the row pass.
    float* acc = &tile->acc[row];
    for (int c = 0; c < tile->dense; ++c, acc += kTilePixels)
      Store(acc, Load<F>(acc) + values[c] * w);
    if (tile->sparse > 0)
      for (uint32_t lanes = Bits(use) & tile->sampled_rows[ly] >> h; lanes; lanes &= lanes - 1) {
        const int l = __builtin_ctz(lanes);
        AddSparse(values, static_cast<float>(w[l]), tile->dense, tile->sparse,
                  &tile->sparse_acc[static_cast<size_t>(row + l) * tile->sparse]);
      }
    if (depth) Store(&tile->depth[row], Load<F>(&tile->depth[row]) + rec[kDepth] * w);
  };
  // Rows in twos: the two alphas' exp chains are independent, so the core overlaps them.
  for (int ly = box.y0; ly <= box.y1; ly += 2) {
    const float dy = (static_cast<float>(tile->y0 + ly) + 0.5f) - rec[kV];
    const float dy1 = (static_cast<float>(tile->y0 + ly + 1) + 0.5f) - rec[kV];
    const RowAlpha<F> a0 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy),
                      a1 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy1);
    blend_row(ly, a0);
    if (ly + 1 <= box.y1) blend_row(ly + 1, a1);
  }
  *used = rows_used | Bits(columns_used) << (16 + h);
  return stopped;
}
int BlendBox(const float* rec, const float* values, bool depth, const SubRect& box, int32_t rank,
             ForwardTile<float>* tile, uint32_t* used) {
  // 8 lanes when the box spans at most 8 columns, else 16.
  if (box.x1 - box.x0 < 8)
    return BlendBoxRows<8>(rec, values, depth, box, rank, std::min(box.x0, 8), tile, used);
  return BlendBoxRows<16>(rec, values, depth, box, rank, 0, tile, used);
}

}  // namespace

template <typename S>
int64_t BlendForward(const RasterCamera& camera, const BasicGaussianInputs<S>& gaussians,
                     const BasicRenderOptions<S>& options, const HugeVector<S>& records,
                     const TileBins<S>& bins, BasicRenderOutput<S>* output, BlendState<S>* state) {
  const int C = gaussians.channels, W = camera.width, H = camera.height;
  const TileGrid grid(camera);
  const int tiles = grid.count();
  const std::vector<uint32_t>& tile_ranges = bins.tile_ranges;
  const HugeVector<uint32_t>& pair_gaussian = bins.pair_gaussian;
  HugeVector<uint32_t>& pair_used = state->pair_used;
  // Every pixel and pair is written by its tile (no serial clearing).
  output->image.resize(static_cast<size_t>(C) * W * H);
  output->alpha.resize(static_cast<size_t>(W) * H);
  output->depth.resize(options.depth ? static_cast<size_t>(W) * H : 0);
  state->final_transmittance.resize(static_cast<size_t>(W) * H);
  state->last_contributor.resize(static_cast<size_t>(W) * H);
  pair_used.resize(pair_gaussian.size());
  std::vector<int64_t> tile_evaluations(tiles, 0);
  tbb::parallel_for(0, tiles, [&](int t) {
    ForwardTile<S> tile;
    tile.x0 = (t % grid.cols) * kTile;
    tile.y0 = (t / grid.cols) * kTile;
    tile.dense = options.sampled ? options.dense_channels : C;
    tile.sparse = C - tile.dense;
    tile.acc.assign(static_cast<size_t>(tile.dense) * kTilePixels, 0.0f);
    if (tile.sparse > 0) {
      tile.sparse_acc.assign(static_cast<size_t>(tile.sparse) * kTilePixels, 0.0f);
      tile.sampled_rows = SampledRows(options.sampled, W, H, tile.x0, tile.y0);
    }
    int active = 0;
    for (int k = 0; k < kTilePixels; ++k) {
      tile.T[k] = 1.0f;
      tile.depth[k] = 0.0f;
      tile.last[k] = 0;
      tile.done[k] = tile.x0 + k % kTile >= W || tile.y0 + k / kTile >= H;
      active += !tile.done[k];
    }
    int64_t evaluations = 0;
    uint32_t j = tile_ranges[t];
    for (; j < tile_ranges[t + 1] && active > 0; ++j) {
      if (j + kPrefetch < tile_ranges[t + 1]) {
        const uint32_t ahead = pair_gaussian[j + kPrefetch];
        Prefetch(&records[static_cast<size_t>(ahead) * kFields],
                 gaussians.values + static_cast<size_t>(ahead) * C);
      }
      const uint32_t g = pair_gaussian[j];
      const S* rec = &records[static_cast<size_t>(g) * kFields];
      const SubRect box = Reach(rec, tile.x0, tile.y0);
      if (box.empty()) {
        pair_used[j] = 0;
        continue;
      }
      evaluations += (box.x1 - box.x0 + 1) * (box.y1 - box.y0 + 1);
      active -= BlendBox(rec, gaussians.values + static_cast<size_t>(g) * C, options.depth, box,
                         static_cast<int32_t>(j - tile_ranges[t] + 1), &tile, &pair_used[j]);
    }
    // The pairs behind the tile's last live pixel blend nothing.
    std::fill(pair_used.begin() + j, pair_used.begin() + tile_ranges[t + 1], 0u);
    tile_evaluations[t] = evaluations;
    for (int k = 0; k < kTilePixels; ++k) {
      const int x = tile.x0 + k % kTile, y = tile.y0 + k / kTile;
      if (x >= W || y >= H) continue;
      const size_t pixel = static_cast<size_t>(y) * W + x;
      auto background = [&](int c) { return options.background ? options.background[c] : S(0); };
      for (int c = 0; c < tile.dense; ++c)
        output->image[static_cast<size_t>(c) * W * H + pixel] =
            tile.acc[static_cast<size_t>(c) * kTilePixels + k] + tile.T[k] * background(c);
      const bool sampled = tile.sampled_rows[k / kTile] >> (k % kTile) & 1;
      for (int c = tile.dense; c < C; ++c)
        output->image[static_cast<size_t>(c) * W * H + pixel] =
            sampled ? tile.sparse_acc[static_cast<size_t>(k) * tile.sparse + c - tile.dense] +
                          tile.T[k] * background(c)
                    : S(0);
      output->alpha[pixel] = 1 - tile.T[k];
      if (options.depth) output->depth[pixel] = tile.depth[k];
      state->final_transmittance[pixel] = tile.T[k];
      state->last_contributor[pixel] = static_cast<uint32_t>(tile.last[k]);
    }
  });
  return std::accumulate(tile_evaluations.begin(), tile_evaluations.end(), int64_t{0});
}

template <typename S>
void ListContributions(const RasterCamera& camera, const HugeVector<S>& records,
                       const TileBins<S>& bins, BasicPixelContributions<S>* out) {
  const std::vector<uint32_t>& tile_ranges = bins.tile_ranges;
  const HugeVector<uint32_t>& pair_gaussian = bins.pair_gaussian;
  const int W = camera.width, H = camera.height;
  const TileGrid grid(camera);
  const int tiles = grid.count();
  struct Entry {
    uint16_t pixel;  // in the tile
    uint32_t gaussian;
    S weight;
  };
  // Per tile, its entries ordered by pixel, then front to back (a counting sort by pixel).
  std::vector<std::vector<Entry>> by_tile(tiles);
  tbb::parallel_for(0, tiles, [&](int t) {
    const int x0 = (t % grid.cols) * kTile, y0 = (t / grid.cols) * kTile;
    std::array<S, kTilePixels> T;
    std::array<int32_t, kTilePixels> last, done;
    for (int k = 0; k < kTilePixels; ++k) {
      T[k] = 1;
      last[k] = 0;
      done[k] = x0 + k % kTile >= W || y0 + k / kTile >= H;
    }
    std::vector<Entry> entries;
    S w[kTile];
    for (uint32_t j = tile_ranges[t]; j < tile_ranges[t + 1]; ++j) {
      const uint32_t g = pair_gaussian[j];
      const S* rec = &records[static_cast<size_t>(g) * kFields];
      const SubRect box = Reach(rec, x0, y0);
      if (box.empty()) continue;
      int32_t stopped = 0;
      for (int ly = box.y0; ly <= box.y1; ++ly) {
        const S dy = (static_cast<S>(y0 + ly) + 0.5f) - rec[kV];
        const int at = ly * kTile + box.x0;
        if (BlendRow(x0 + box.x0, x0 + box.x1 + 1, dy, rec[kU], rec[kA], rec[kB], rec[kC],
                     rec[kOpacity], static_cast<int32_t>(j - tile_ranges[t] + 1), &T[at], w,
                     &last[at], &done[at], &stopped) == 0)
          continue;
        for (int i = 0; i <= box.x1 - box.x0; ++i)
          if (w[i] > 0) entries.push_back({static_cast<uint16_t>(at + i), g, w[i]});
      }
    }
    std::array<uint32_t, kTilePixels + 1> start{};
    for (const Entry& e : entries) ++start[e.pixel + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<Entry>& sorted = by_tile[t];
    sorted.resize(entries.size());
    for (const Entry& e : entries) sorted[start[e.pixel]++] = e;
  });

  out->width = W;
  out->height = H;
  out->offsets.assign(static_cast<size_t>(W) * H + 1, 0);
  for (int t = 0; t < tiles; ++t)
    for (const Entry& e : by_tile[t]) {
      const int x = (t % grid.cols) * kTile + e.pixel % kTile,
                y = (t / grid.cols) * kTile + e.pixel / kTile;
      ++out->offsets[static_cast<size_t>(y) * W + x + 1];
    }
  std::partial_sum(out->offsets.begin(), out->offsets.end(), out->offsets.begin());
  out->gaussian.resize(out->offsets.back());
  out->weight.resize(out->offsets.back());
  tbb::parallel_for(0, tiles, [&](int t) {
    const std::vector<Entry>& entries = by_tile[t];
    for (size_t k = 0; k < entries.size();) {
      const int local = entries[k].pixel;
      const int x = (t % grid.cols) * kTile + local % kTile,
                y = (t / grid.cols) * kTile + local / kTile;
      uint64_t at = out->offsets[static_cast<size_t>(y) * W + x];
      for (; k < entries.size() && entries[k].pixel == local; ++k, ++at) {
        out->gaussian[at] = entries[k].gaussian;
        out->weight[at] = entries[k].weight;
      }
    }
  });
}

template int64_t BlendForward(const RasterCamera&, const BasicGaussianInputs<float>&,
                              const BasicRenderOptions<float>&, const HugeVector<float>&,
                              const TileBins<float>&, BasicRenderOutput<float>*,
                              BlendState<float>*);
template int64_t BlendForward(const RasterCamera&, const BasicGaussianInputs<double>&,
                              const BasicRenderOptions<double>&, const HugeVector<double>&,
                              const TileBins<double>&, BasicRenderOutput<double>*,
                              BlendState<double>*);
template void ListContributions(const RasterCamera&, const HugeVector<float>&,
                                const TileBins<float>&, BasicPixelContributions<float>*);
template void ListContributions(const RasterCamera&, const HugeVector<double>&,
                                const TileBins<double>&, BasicPixelContributions<double>*);

}  // namespace sg::raster
