// Scaffold-GS's anchor growing and pruning (training_statis, adjust_anchor, anchor_growing).
//
// Statistics are store companions, so they follow pruning and growing: per anchor the summed
// opacity of its neural Gaussians and the number of views it was in the frustum of
// (anchor.position: "stats.opacity", "stats.visits"); per neural Gaussian slot the summed
// view-space gradient norm and the number of views it was drawn in (anchor.offsets:
// "stats.gradient", "stats.count", k columns).
#pragma once

#include <random>
#include <vector>

#include "core/optim/parameter_store.h"

namespace sg {

class Config;

// What one training step saw (Stage1ViewCost::Evaluation has these).
struct AnchorViewStatistics {
  const std::vector<int>* visible_anchors = nullptr;    // in the frustum
  const std::vector<int>* anchor = nullptr;             // per neural Gaussian
  const std::vector<int>* slot = nullptr;               // per neural Gaussian, offset index
  const std::vector<float>* opacity = nullptr;          // per neural Gaussian
  const std::vector<float>* mean2d_gradient = nullptr;  // per neural Gaussian, NDC (3DGS)
  const std::vector<uint8_t>* drawn = nullptr;          // per neural Gaussian: radii > 0
};

void AccumulateAnchorStatistics(ParameterStore* store, const AnchorViewStatistics& view);

struct AnchorAdjustOptions {
  double voxel_size = 0.01;        // epsilon of the anchor grid
  double grad_threshold = 0.0002;  // level i grows where the mean gradient >= this x 2^i
  int levels = 3;                  // Scaffold-GS update_depth; level i uses voxels eps 16 / 4^i
  double min_opacity = 0.005;      // prune where summed opacity < this x visits ...
  int min_visits = 80;             // ... once visited more than this; slots need half as many draws

  // stage1.densify_grad_threshold, densify_levels, prune_min_opacity, prune_min_visits; the voxel
  // size is the model's.
  static AnchorAdjustOptions FromConfig(const Config& config, double voxel_size);
};

struct AnchorAdjustResult {
  int grown = 0, pruned = 0;
};

// Grows anchors (into empty voxels only, features the element-wise max of their sources', zero
// offsets, log-scaling log(voxel)), then prunes, and resets the statistics that were used, as
// Scaffold-GS's adjust_anchor. Rows are appended and removed in the store (optimiser moments
// follow; new rows start at zero).
AnchorAdjustResult AdjustAnchors(ParameterStore* store, const AnchorAdjustOptions& options,
                                 std::mt19937_64& rng);

}  // namespace sg
