// Scaffold-GS's generate_neural_gaussians with the paper's segmentation decoders, for one view,
// and its analytic backward. For every anchor in the view frustum, with u = x - camera centre:
//   input  [f^g, u / |u|, |u|]      -> opacity MLP (k, tanh), covariance MLP (7k), colour MLP (3k,
//   sigmoid) input  [f^s, x]                 -> F_I (k x |g|), F_H (k x |h|) Gaussian j: mean x +
//   offset_j * exp(s[0:3]), scale exp(s[3:6]) * sigmoid(cov[0:3]),
//               rotation cov[3:7] (normalised by the rasterizer), opacity tanh(.) where > 0
// Gaussians with opacity <= 0 are dropped, as Scaffold-GS masks them. Channels handed to the
// rasterizer: RGB, then g and h when the segmentation field is decoded.
#pragma once

#include <new>
#include <utility>
#include <vector>

#include "core/model/anchor_model.h"
#include "core/model/mlp.h"
#include "rasterizer/rasterizer.h"

namespace sg {

// Block indices of the stage-1 tensors (AnchorModel::TensorNames order); decoder d's four
// tensors start at kFirstDecoderBlock + 4 d, in AnchorModel::Decoders() order.
enum Stage1Block {
  kPositionBlock,
  kOffsetsBlock,
  kFeatureBlock,
  kScalingBlock,
  kSegmentationBlock,
  kFirstDecoderBlock
};
enum Stage1Decoder {
  kOpacityDecoder,
  kCovDecoder,
  kColorDecoder,
  kInstanceDecoder,
  kHierarchicalDecoder,
  kNumDecoders
};
constexpr int kNumStage1Blocks = kFirstDecoderBlock + 4 * kNumDecoders;

// Huge-page arrays whose resize leaves new elements uninitialised: the decoder writes every entry,
// and zeroing them first would cost as much as the writes.
template <typename T>
struct UninitialisedHugePageAllocator : raster::HugePageAllocator<T> {
  UninitialisedHugePageAllocator() = default;
  template <typename U>
  UninitialisedHugePageAllocator(const UninitialisedHugePageAllocator<U>&) {}
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};
template <typename T>
using UninitialisedHugeVector = std::vector<T, UninitialisedHugePageAllocator<T>>;

template <typename S>
struct NeuralGaussians {
  int count = 0;
  int channels = 3;  // RGB, + |g| + |h| with the segmentation field
  // In the rasterizer's layout, on huge pages (the rasterizer reads them in scattered order).
  UninitialisedHugeVector<S> means, log_scales, rotations, opacity_logits, values;
  std::vector<int> anchor;  // per Gaussian: its anchor
  std::vector<int> slot;    // per Gaussian: its offset index j in 0..k-1
  std::vector<S> opacity;   // per Gaussian: tanh opacity in (0, 1)

  raster::BasicGaussianInputs<S> Inputs() const {
    return {count,
            channels,
            means.data(),
            log_scales.data(),
            rotations.data(),
            opacity_logits.data(),
            values.data()};
  }
};

// dL/d of each Gaussian attribute, in the rasterizer's layout; null entries count as zero.
template <typename S>
struct NeuralGaussianGradients {
  const S* means = nullptr;
  const S* log_scales = nullptr;
  const S* rotations = nullptr;
  const S* opacity_logits = nullptr;
  const S* values = nullptr;
};

template <typename S>
class NeuralGaussianDecoder {
 public:
  // `parameters` are the kNumStage1Blocks stage-1 tensors; they must stay alive until Backward.
  void Decode(const AnchorModelOptions& sizes, int num_anchors, const double* const* parameters,
              const raster::RasterCamera& camera, bool segmentation, NeuralGaussians<S>* out);

  // Writes dL/d(block) for every non-null gradients[b] (overwritten, zero where the view has no
  // influence), given the Gaussians' gradients. The anchor positions get their gradient through
  // the means, the view direction and distance, and F_I/F_H's input.
  void Backward(const NeuralGaussianGradients<S>& g, double** gradients) const;

  // Anchors of the last Decode inside the view frustum (Scaffold-GS's voxel_visible_mask).
  const std::vector<int>& visible_anchors() const { return visible_; }

 private:
  AnchorModelOptions sizes_;
  int num_anchors_ = 0;
  const double* const* parameters_ = nullptr;
  bool segmentation_ = false;
  S centre_[3] = {0, 0, 0};
  std::vector<int> visible_;
  std::vector<int> gaussian_of_;  // per (visible row, offset): Gaussian index or -1
  MlpWeights<S> decoders_[kNumDecoders];
  // Per visible anchor (row-major): the inputs [f^g, dir, dist] and [f^s, x], each decoder's hidden
  // activations and the opacity decoder's output. Per Gaussian: the derivatives of its opacity
  // logit, three log-scales and three colours by their decoder outputs.
  UninitialisedHugeVector<S> geometry_input_, segmentation_input_, hidden_[kNumDecoders], opacity_,
      output_derivatives_;
};

// Anchors whose Gaussians can reach the image: the sphere around x of radius
// max_j |offset_j * exp(s[0:3])| + 4 max exp(s[3:6]) meets the view frustum widened by 2 pixels
// (the rasterizer's 0.3 px dilation) and lies beyond the near plane. Culling is conservative, so
// it never changes a render.
std::vector<int> FrustumCullAnchors(const raster::RasterCamera& camera, int num_anchors,
                                    const double* positions, const double* offsets,
                                    const double* scaling, int num_offsets);

}  // namespace sg
