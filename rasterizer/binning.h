// Tile binning: the visible Gaussians are put in depth order once (a stable radix sort of the float
// depth: ties keep the index order, as in the reference renderer), then split into fixed blocks
// (independent of the thread count) that list their tiles and count their pairs per tile, so that
// they can scatter the Gaussian-tile pairs in parallel, without atomics, each tile's list coming
// out in depth order.
#pragma once

#include <cstdint>
#include <vector>

#include "rasterizer/huge_pages.h"

namespace sg::raster {

struct RasterCamera;

// The Gaussian-tile pairs of one forward, and the blocks they were made in (the backward walks the
// same blocks to sum each Gaussian's pairs).
template <typename S>
struct TileBins {
  std::vector<uint32_t> tile_ranges;   // per tile: [begin, end) into pair_gaussian
  HugeVector<uint32_t> pair_gaussian;  // Gaussian of each pair, tiles in order, depth sorted
  HugeVector<uint32_t> order;          // visible Gaussians in depth order
  int sorted = 0, block_size = 0, blocks = 0;         // visible Gaussians in binning blocks
  std::vector<std::vector<uint32_t>> tiles_of_block;  // per block: its Gaussians' tiles in order
  std::vector<std::vector<uint32_t>> pairs_of_block;  // ... and the pair index of each
  HugeVector<uint32_t> tile_count;                    // per sorted Gaussian: its tiles
  // Working buffers, kept between calls so that repeated renders reuse their pages instead of
  // faulting in megabytes anew.
  HugeVector<uint64_t> sort_items, sort_next;  // depth sort: (key, index)
  HugeVector<S> sorted_records;                // projection records in depth order
  HugeVector<uint32_t> block_tile;             // per binning block and tile: pairs, cursors
};

// The indices of the visible Gaussians (kOpacity > 0) among the `count` projection records
// (rasterizer/tiles.h) ordered by the float value of their depth, stably (ties keep the index
// order, as in the reference renderer). `items` and `next` are scratch.
template <typename S>
void SortVisibleByDepth(const HugeVector<S>& records, int count, HugeVector<uint32_t>* order,
                        HugeVector<uint64_t>* items, HugeVector<uint64_t>* next);

// Bins the Gaussians bins->order (from SortVisibleByDepth) into the tiles whose pixel centres
// they can reach with alpha >= 1/255; visible[i] (count entries) becomes 1 for the Gaussians that
// reach a tile.
template <typename S>
void BinTiles(const RasterCamera& camera, const HugeVector<S>& records, int count,
              TileBins<S>* bins, std::vector<uint8_t>* visible);

}  // namespace sg::raster
