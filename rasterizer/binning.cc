#include "rasterizer/binning.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <utility>

#include "rasterizer/rasterizer.h"
#include "rasterizer/simd.h"
#include "rasterizer/tiles.h"

namespace sg::raster {
namespace {

// Minimum over the rectangle [x0, x1] x [y0, y1] (offsets from the mean) of the quadratic form
// A x² + 2 B x y + C y² of a positive definite conic; b_a = B / A and b_c = B / C give the
// minimising y on a vertical side (-b_c x) and x on a horizontal one (-b_a y). F is a scalar or
// SIMD lanes (one rectangle per lane).
template <typename F, typename S>
F MinQuadratic(S A, S B, S C, S b_a, S b_c, F x0, F x1, F y0, F y1) {
  auto q = [&](F x, F y) { return A * x * x + 2 * B * x * y + C * y * y; };
  auto clamp = [](F v, F lo, F hi) { return MinOf<F>(MaxOf<F>(v, lo), hi); };
  F best = MinOf<F>(q(x0, clamp(-b_c * x0, y0, y1)), q(x1, clamp(-b_c * x1, y0, y1)));
  best = MinOf<F>(best, q(clamp(-b_a * y0, x0, x1), y0));
  best = MinOf<F>(best, q(clamp(-b_a * y1, x0, x1), y1));
  const F zero{};
  return ((x0 <= zero) & (zero <= x1) & (y0 <= zero) & (zero <= y1)) ? zero : best;
}

// Column and row of lane l when a Gaussian's tiles, n columns wide (at most 16 tiles), are laid
// out over the lanes row by row.
struct TileLanes {
  std::array<std::array<int32_t, kTile>, kTile + 1> column{}, row{};
  constexpr TileLanes() {
    for (int n = 1; n <= kTile; ++n)
      for (int l = 0; l < kTile; ++l) {
        column[n][l] = l % n;
        row[n][l] = l / n;
      }
  }
};
constexpr TileLanes kTileLanes;

// Calls f(tile) for every tile whose pixel centres the Gaussian can reach with alpha >= 1/255,
// row by row. The exact ellipse-rectangle test runs in SIMD lanes, one tile per lane, for the
// float records of up to 16 tiles (nearly every Gaussian).
template <typename S, typename F>
void ForEachTile(const S* rec, const TileGrid& grid, const RasterCamera& cam, F&& f) {
  const S u = rec[kU], v = rec[kV], half_width = rec[kHalfWidth], half_height = rec[kHalfHeight];
  // Pixel centres i + 0.5 within the extent's bounding box (clamped before the integer cast, as
  // footprints can be huge).
  auto first = [](S lo, int n) {
    return static_cast<int>(std::clamp<S>(std::ceil(lo - S(0.5)), S(0), S(n)));
  };
  auto last = [](S hi, int n) {
    return static_cast<int>(std::clamp<S>(std::floor(hi - S(0.5)), S(-1), S(n - 1)));
  };
  const int x_lo = first(u - half_width, cam.width), x_hi = last(u + half_width, cam.width);
  const int y_lo = first(v - half_height, cam.height), y_hi = last(v + half_height, cam.height);
  if (x_lo > x_hi || y_lo > y_hi) return;
  const S b_a = rec[kB] / rec[kA], b_c = rec[kB] / rec[kC];
  const int tx0 = x_lo / kTile, ty0 = y_lo / kTile;
  const int nx = x_hi / kTile - tx0 + 1, ny = y_hi / kTile - ty0 + 1;
  if constexpr (std::is_same_v<S, float>) {
    if (nx * ny <= kTile) {
      const vi column = Load<vi>(kTileLanes.column[nx].data()) + tx0;
      const vi row = Load<vi>(kTileLanes.row[nx].data()) + ty0;
      // The tile's pixels within the bounding box, as in the scalar loop below.
      auto offsets = [](vi tile, int lo, int hi, S mean, vf* a, vf* b) {
        const vi begin = tile * kTile, end = begin + (kTile - 1);
        *a = __builtin_convertvector(begin > lo ? begin : lo, vf) + 0.5f - mean;
        *b = __builtin_convertvector(end < hi ? end : hi, vf) + 0.5f - mean;
      };
      vf x0, x1, y0, y1;
      offsets(column, x_lo, x_hi, u, &x0, &x1);
      offsets(row, y_lo, y_hi, v, &y0, &y1);
      const vi hit =
          (Row<kTile>::kColumns < nx * ny) &
          (MinQuadratic(rec[kA], rec[kB], rec[kC], b_a, b_c, x0, x1, y0, y1) <= rec[kExtent2]);
      for (uint32_t bits = Bits(hit); bits != 0; bits &= bits - 1) {
        const int l = __builtin_ctz(bits);
        f(row[l] * grid.cols + column[l]);
      }
      return;
    }
  }
  for (int ty = ty0; ty < ty0 + ny; ++ty) {
    for (int tx = tx0; tx < tx0 + nx; ++tx) {
      // Exact ellipse-rectangle test over the tile's pixel centres.
      const S x0 = std::max(tx * kTile, x_lo) + 0.5f - u;
      const S x1 = std::min(tx * kTile + kTile - 1, x_hi) + 0.5f - u;
      const S y0 = std::max(ty * kTile, y_lo) + 0.5f - v;
      const S y1 = std::min(ty * kTile + kTile - 1, y_hi) + 0.5f - v;
      if (MinQuadratic(rec[kA], rec[kB], rec[kC], b_a, b_c, x0, x1, y0, y1) <= rec[kExtent2])
        f(ty * grid.cols + tx);
    }
  }
}

}  // namespace

// An LSD radix sort of (key, index) items, 8 bits a pass, the key being the float's bits mapped to
// unsigned integers of the same order. The four digits' counts are taken in the pass that makes the
// items, and a pass whose digit is the same for every item is skipped (the top byte, when the
// depths are within a factor of two or so). Serial: split over threads, its passes took longer
// than they saved.
template <typename S>
void SortVisibleByDepth(const HugeVector<S>& records, int count, HugeVector<uint32_t>* order,
                        HugeVector<uint64_t>* items, HugeVector<uint64_t>* next) {
  constexpr int kDigitBits = 8, kDigits = 1 << kDigitBits, kPasses = 32 / kDigitBits;
  std::array<std::array<uint32_t, kDigits>, kPasses> start{};  // counts, then cursors
  items->resize(static_cast<size_t>(count));
  size_t n = 0;
  for (int i = 0; i < count; ++i) {
    const S* rec = &records[static_cast<size_t>(i) * kFields];
    if (!(rec[kOpacity] > 0)) continue;
    const float depth = static_cast<float>(rec[kDepth]);
    uint32_t bits;
    std::memcpy(&bits, &depth, sizeof(bits));
    const uint32_t key = bits & 0x80000000u ? ~bits : bits | 0x80000000u;
    for (int p = 0; p < kPasses; ++p) ++start[p][key >> (kDigitBits * p) & (kDigits - 1)];
    (*items)[n++] = uint64_t{key} << 32 | static_cast<uint32_t>(i);
  }
  items->resize(n);
  next->resize(n);
  for (int p = 0; p < kPasses; ++p) {
    const int shift = 32 + kDigitBits * p;
    if (std::find(start[p].begin(), start[p].end(), n) != start[p].end()) continue;
    uint32_t at = 0;
    for (uint32_t& cursor : start[p]) at += std::exchange(cursor, at);
    uint32_t* cursor = start[p].data();
    const uint64_t* from = items->data();
    uint64_t* to = next->data();
    for (size_t k = 0; k < n; ++k) to[cursor[from[k] >> shift & (kDigits - 1)]++] = from[k];
    items->swap(*next);
  }
  order->resize(n);
  for (size_t k = 0; k < n; ++k) (*order)[k] = static_cast<uint32_t>((*items)[k]);
}

template <typename S>
void BinTiles(const RasterCamera& camera, const HugeVector<S>& records, int count,
              TileBins<S>* bins, std::vector<uint8_t>* visible) {
  TileBins<S>& w = *bins;
  const TileGrid grid(camera);
  const int tiles = grid.count();
  const int sorted = static_cast<int>(w.order.size());
  // The records in depth order, so that the passes below stream.
  w.sorted_records.resize(static_cast<size_t>(sorted) * kFields);
  tbb::parallel_for(
      tbb::blocked_range<int>(0, sorted, 4096), [&](const tbb::blocked_range<int>& r) {
        for (int k = r.begin(); k < r.end(); ++k) {
          if (k + kPrefetch < r.end())
            __builtin_prefetch(&records[static_cast<size_t>(w.order[k + kPrefetch]) * kFields]);
          std::copy_n(&records[static_cast<size_t>(w.order[k]) * kFields], kFields,
                      &w.sorted_records[static_cast<size_t>(k) * kFields]);
        }
      });
  const int block_size = std::max(1024, (sorted + 63) / 64);
  const int blocks = (sorted + block_size - 1) / block_size;
  w.sorted = sorted;
  w.block_size = block_size;
  w.blocks = blocks;
  w.block_tile.assign(static_cast<size_t>(blocks) * tiles, 0);  // pairs, then cursors
  w.tiles_of_block.resize(static_cast<size_t>(blocks));
  w.pairs_of_block.resize(static_cast<size_t>(blocks));
  w.tile_count.resize(static_cast<size_t>(sorted));
  visible->assign(static_cast<size_t>(count), 0);
  tbb::parallel_for(0, blocks, [&](int b) {
    uint32_t* per_tile = &w.block_tile[static_cast<size_t>(b) * tiles];
    std::vector<uint32_t>& list = w.tiles_of_block[b];
    list.clear();
    for (int k = b * block_size; k < std::min(sorted, (b + 1) * block_size); ++k) {
      const size_t before = list.size();
      ForEachTile(&w.sorted_records[static_cast<size_t>(k) * kFields], grid, camera, [&](int t) {
        ++per_tile[t];
        list.push_back(static_cast<uint32_t>(t));
      });
      w.tile_count[k] = static_cast<uint32_t>(list.size() - before);
      (*visible)[w.order[k]] = w.tile_count[k] > 0;
    }
  });
  w.tile_ranges.assign(static_cast<size_t>(tiles) + 1, 0);
  uint32_t num_pairs = 0;
  for (int t = 0; t < tiles; ++t) {
    for (int b = 0; b < blocks; ++b) {
      uint32_t& slot = w.block_tile[static_cast<size_t>(b) * tiles + t];
      const uint32_t n = slot;
      slot = num_pairs;
      num_pairs += n;
    }
    w.tile_ranges[t + 1] = num_pairs;
  }
  w.pair_gaussian.resize(num_pairs);
  tbb::parallel_for(0, blocks, [&](int b) {
    uint32_t* cursor = &w.block_tile[static_cast<size_t>(b) * tiles];
    const std::vector<uint32_t>& tiles_of = w.tiles_of_block[b];
    std::vector<uint32_t>& pairs_of = w.pairs_of_block[b];
    pairs_of.resize(tiles_of.size());
    size_t q = 0;
    for (int k = b * block_size; k < std::min(sorted, (b + 1) * block_size); ++k)
      for (uint32_t n = 0; n < w.tile_count[k]; ++n, ++q) {
        const uint32_t j = cursor[tiles_of[q]]++;
        w.pair_gaussian[j] = w.order[k];
        pairs_of[q] = j;
      }
  });
}

template void SortVisibleByDepth(const HugeVector<float>&, int, HugeVector<uint32_t>*,
                                 HugeVector<uint64_t>*, HugeVector<uint64_t>*);
template void SortVisibleByDepth(const HugeVector<double>&, int, HugeVector<uint32_t>*,
                                 HugeVector<uint64_t>*, HugeVector<uint64_t>*);
template void BinTiles(const RasterCamera&, const HugeVector<float>&, int, TileBins<float>*,
                       std::vector<uint8_t>*);
template void BinTiles(const RasterCamera&, const HugeVector<double>&, int, TileBins<double>*,
                       std::vector<uint8_t>*);

}  // namespace sg::raster
