// Rendering a stage-1 model at one view: decode the neural Gaussians of the anchors in the frustum
// (core/model/neural_gaussians.h) and splat RGB, and with the segmentation field the instance and
// hierarchical maps, in one rasterisation. Keeps what the backward needs.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/io/ply.h"
#include "core/model/neural_gaussians.h"
#include "core/optim/parameter_store.h"
#include "rasterizer/rasterizer.h"

namespace sg {

template <typename S>
struct Stage1Render {
  NeuralGaussianDecoder<S> decoder;
  NeuralGaussians<S> gaussians;
  raster::BasicRasterizer<S> rasterizer;
  raster::BasicRenderOutput<S> output;  // channels: RGB, then g and h with the segmentation field
  std::vector<S> background;            // per channel; the rasterizer's backward reads it
};

// `parameters`: the stage-1 tensors in AnchorModel::TensorNames order. The background colours RGB;
// the feature channels have a zero background. With `feature_pixels` (H x W, alive until the
// backward) the feature channels are blended only where it is non-zero.
template <typename S>
void RenderStage1(const AnchorModelOptions& sizes, int num_anchors, const double* const* parameters,
                  const raster::RasterCamera& camera, const float background[3], bool segmentation,
                  Stage1Render<S>* render, const uint8_t* feature_pixels = nullptr);

// The stage-1 tensors' data pointers, in block order.
std::vector<const double*> Stage1Parameters(const ParameterStore& store);

// A render for looking at: RGB (CV_32FC3), alpha (CV_32FC1) and the feature maps (planar
// D x H x W, empty without the segmentation field).
struct Stage1Image {
  cv::Mat rgb, alpha;
  std::vector<float> instance, hierarchical;
  int instance_dim = 0, hierarchical_dim = 0;
  int gaussians = 0;
};
Stage1Image RenderStage1Image(const ParameterStore& store, const raster::RasterCamera& camera,
                              const float background[3], bool segmentation);

// The model's geometry with every neural Gaussian carrying its anchor's row of `values_of_anchor`
// (N x C), drawing only the anchors with keep[i] != 0 when `keep` is given: planar C x H x W
// channels over `background` (C values, or null for zero), and alpha when asked.
std::vector<float> RenderAnchorValues(const ParameterStore& store,
                                      const raster::RasterCamera& camera,
                                      const RowMatrix<float>& values_of_anchor,
                                      const float* background = nullptr,
                                      const std::vector<uint8_t>* keep = nullptr,
                                      std::vector<float>* alpha = nullptr);

// The model's geometry with every neural Gaussian coloured by its anchor (`colour_of_anchor`, RGB
// in [0, 1]), drawing only the anchors with keep[i] != 0 when `keep` is given (a selection). Writes
// alpha (CV_32FC1) when asked. For SuperG, instance and part pictures and query masks.
cv::Mat RenderAnchorColours(const ParameterStore& store, const raster::RasterCamera& camera,
                            const std::vector<cv::Vec3f>& colour_of_anchor,
                            const float background[3], const std::vector<uint8_t>* keep = nullptr,
                            cv::Mat* alpha = nullptr);

// Per anchor: the rendered, per-pixel normalised instance and hierarchical features of the given
// views, gathered back onto the anchors with the blend weights of their Gaussians (sum over
// pixels p of w_gp f_p, which is the rasterizer's channel gradient for the upstream gradient f),
// then normalised. Rendered features are what the contrastive losses shaped; a single Gaussian's
// own feature is free in directions the blend does not see. Pixels whose feature differs from a
// neighbour's (cosine <= interior_cosine) are left out: they blend two regions across a boundary.
// Anchors no view draws get their decoded features.
struct AnchorSegmentation;
AnchorSegmentation LiftAnchorSegmentation(const ParameterStore& store,
                                          const std::vector<raster::RasterCamera>& cameras,
                                          float interior_cosine = 0.95f);

// The neural Gaussians decoded at `camera` (Scaffold-GS's Gaussians depend on the view) as a
// standard 3DGS PLY cloud (SH degree 0), coloured by anchor (or, with no colours, in their decoded
// colours at `camera`), with `labels_of_anchor` written as extra per-Gaussian properties named
// `label_names` (e.g. superg, instance, part); only the anchors with keep[a] != 0 when `keep` is
// given.
GaussianCloud NeuralGaussianCloud(const ParameterStore& store, const raster::RasterCamera& camera,
                                  const std::vector<cv::Vec3f>& colour_of_anchor,
                                  const std::vector<std::string>& label_names,
                                  const std::vector<std::vector<int>>& labels_of_anchor,
                                  const std::vector<uint8_t>* keep = nullptr);

}  // namespace sg
