// The sparse pixel-to-SuperG weights of one view (paper stage 3; the structure worth
// exploiting): with the geometry and the assignment frozen, a rendered per-SuperG feature map is
// the linear map L̂_p = sum_j W_pj l̂_j, where W_pj sums over the neural Gaussians at pixel p their
// blend weight (alpha T) times their anchor's association A_ij with SuperG j (one for the anchor's
// own SuperG when the association is hard). Each row sums to the pixel's alpha. Rendered once per
// view, it replaces re-rasterising 512 channels at every step.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "core/model/anchor_association.h"
#include "core/model/mlp.h"
#include "core/optim/parameter_store.h"
#include "rasterizer/rasterizer.h"

namespace sg {

// Compressed rows: row r is pixel pixels[r] (= y W + x) and owns entries [offsets[r], offsets[r+1])
// of (superg, weight), SuperGs ascending. Pixels nothing covers have no row.
struct SuperGWeights {
  int width = 0, height = 0, num_superg = 0;
  std::vector<int32_t> pixels;
  std::vector<uint32_t> offsets{0};
  std::vector<int32_t> superg;
  std::vector<float> weight;

  int rows() const { return static_cast<int>(pixels.size()); }
  // The SuperG with the largest weight in row r (ties: the smaller id), or -1 when none has weight:
  // "the SuperG under the pixel", for clicks and the viewer's pick buffers.
  int Strongest(int r) const;
  size_t entries() const { return superg.size(); }
  size_t bytes() const;
  // W F for per-SuperG values F (num_superg x D): rows x D.
  template <typename S>
  RowMatrix<S> Apply(const RowMatrix<S>& values) const;
};

// One view's stage-3 supervision: rows of `weights` are the supervised pixels (under an instance
// mask), each with the CLIP feature of its mask.
struct LanguageViewTargets {
  SuperGWeights weights;
  std::vector<int32_t> target_of_row;  // row of `targets` per weights row
  RowMatrix<float> targets;            // masks x D, unit CLIP features
  size_t bytes() const { return weights.bytes() + target_of_row.size() * 4 + targets.size() * 4; }
};

// Renders the weights of the stage-1 model at `camera`, for the pixels where `pixel_mask`
// (CV_8U, H x W) is non-zero, or all pixels when it is empty.
SuperGWeights RenderSuperGWeights(const ParameterStore& stage1,
                                  const AnchorAssociation& association, int num_superg,
                                  const raster::RasterCamera& camera,
                                  const cv::Mat& pixel_mask = cv::Mat());

}  // namespace sg
