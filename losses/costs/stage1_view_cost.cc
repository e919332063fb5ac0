#include "losses/costs/stage1_view_cost.h"

#include <cmath>
#include <type_traits>

#include "core/error.h"
#include "core/model/mlp.h"
#include "core/model/stage1_renderer.h"
#include "core/phase_profile.h"
#include "losses/kernels/image_losses.h"
#include "rasterizer/huge_pages.h"

namespace sg {

std::vector<int32_t> Stage1ViewCost::BlockSizes(const AnchorModelOptions& z, int n) {
  const int k = z.num_offsets;
  std::vector<int32_t> sizes = {3 * n, 3 * k * n, z.feature_dim * n, 6 * n, z.segmentation_dim * n};
  for (const MlpShape& s : AnchorModel::DecoderShapes(z))
    sizes.insert(sizes.end(), {s.in * s.hidden, s.hidden, s.hidden * s.out, s.out});
  return sizes;
}

Stage1ViewCost::Stage1ViewCost(const AnchorModelOptions& sizes, int num_anchors,
                               const raster::RasterCamera& camera, const std::vector<float>* target,
                               const MaskHierarchy* masks, std::vector<Term> terms,
                               const Options& options)
    : ScalarObjectiveCost(BlockSizes(sizes, num_anchors)),
      sizes_(sizes),
      num_anchors_(num_anchors),
      camera_(camera),
      target_(target),
      masks_(masks),
      terms_(std::move(terms)),
      options_(options) {
  if (terms_.empty()) throw Error("stage1.losses", "no losses for the view");
  if (!target_ || target_->size() != size_t(3) * camera.width * camera.height)
    throw Error("Stage1ViewCost", "target must be 3 x H x W for the camera's image size");
  for (const Term& t : terms_) {
    phase_names_.push_back("loss " + t.loss->name());
    if (t.loss->needs_masks() && !masks_)
      throw Error(t.loss->name(), "needs SAM masks, and the view has none");
    segmentation_ = segmentation_ || t.loss->needs_segmentation_field();
  }
  sample_in_render_ = true;
  for (const Term& t : terms_)
    if (t.loss->needs_segmentation_field() && !t.loss->reads_feature_sample())
      sample_in_render_ = false;
}

PixelSample Stage1ViewCost::feature_sample() const {
  const int64_t pixels = int64_t{camera_.width} * camera_.height;
  PixelSample sample;
  if (options_.feature_pixels > 0 && options_.feature_pixels < pixels) {
    sample.fraction = static_cast<double>(options_.feature_pixels) / pixels;
    sample.seed = static_cast<uint64_t>(step_);
  }
  return sample;
}

bool Stage1ViewCost::EvaluateObjective(double const* const* parameters, double* objective,
                                       double** gradients) const {
  return options_.double_precision ? EvaluateAs<double>(parameters, objective, gradients)
                                   : EvaluateAs<float>(parameters, objective, gradients);
}

template <typename S>
bool Stage1ViewCost::EvaluateAs(double const* const* parameters, double* objective,
                                double** gradients) const {
  const PixelSample sample = feature_sample();
  std::vector<uint8_t> feature_pixels;
  if (segmentation_ && sample_in_render_ && !sample.all())
    feature_pixels = sample.Mask(int64_t{camera_.width} * camera_.height);
  Stage1Render<S> r;
  RenderStage1(sizes_, num_anchors_, parameters, camera_, options_.background.data(), segmentation_,
               &r, feature_pixels.empty() ? nullptr : feature_pixels.data());
  const int W = camera_.width, H = camera_.height;
  const size_t plane = size_t(W) * H;
  const int C = r.gaussians.channels;

  ViewRender<S> render;
  render.width = W;
  render.height = H;
  render.rgb = r.output.image.data();
  if (segmentation_) {
    render.instance = render.rgb + 3 * plane;
    render.hierarchical = render.instance + sizes_.instance_dim * plane;
    render.instance_dim = sizes_.instance_dim;
    render.hierarchical_dim = sizes_.hierarchical_dim;
    render.feature_sample = sample;
  }
  render.gaussians = r.gaussians.count;
  render.log_scales = r.gaussians.log_scales.data();
  const ViewSupervision supervision{target_, masks_};

  // In huge pages from the mapping cache, as the render's own buffers: at 986x728 with 35
  // channels the image gradient is 100 MB, which a plain vector would map and fault in afresh
  // every step.
  raster::HugeVector<S> d_image(gradients ? size_t(C) * plane : 0, S(0));
  raster::HugeVector<S> d_log_scales(gradients ? r.gaussians.log_scales.size() : 0, S(0));
  ViewRenderGradient<S> d_render;
  if (gradients) {
    d_render.rgb = d_image.data();
    if (segmentation_) {
      d_render.instance = d_render.rgb + 3 * plane;
      d_render.hierarchical = d_render.instance + sizes_.instance_dim * plane;
    }
    d_render.log_scales = d_log_scales.data();
  }
  std::vector<double> values;
  double total = 0;
  for (size_t k = 0; k < terms_.size(); ++k) {
    const Term& t = terms_[k];
    ScopedPhase phase(phase_names_[k].c_str());
    const double v =
        t.loss->Evaluate(render, supervision, t.weight, gradients ? &d_render : nullptr);
    if (!std::isfinite(v)) return false;
    values.push_back(v);
    total += t.weight * v;
  }
  *objective = std::max(total, 0.0);
  if (!gradients) return true;

  ScopedPhase backward("rasterize backward");
  raster::BasicGaussianGradients<S> g;
  r.rasterizer.Backward(d_image.data(), nullptr, nullptr, &g);
  backward.Stop();
  ScopedPhase decoder_backward("decoder backward");
  for (size_t k = 0; k < d_log_scales.size(); ++k) g.log_scales[k] += d_log_scales[k];
  r.decoder.Backward({g.means.data(), g.log_scales.data(), g.rotations.data(),
                      g.opacity_logits.data(), g.values.data()},
                     gradients);
  decoder_backward.Stop();

  ScopedPhase statistics("view statistics (PSNR, visibility)");
  last_.term_values = values;
  if constexpr (std::is_same_v<S, float>) {
    last_.psnr = Psnr(BasicPlanarImage<S>{render.rgb, 3, H, W},
                      BasicPlanarImage<S>{target_->data(), 3, H, W});
  } else {
    const std::vector<S> target(target_->begin(), target_->end());
    last_.psnr =
        Psnr(BasicPlanarImage<S>{render.rgb, 3, H, W}, BasicPlanarImage<S>{target.data(), 3, H, W});
  }
  last_.gaussians = r.gaussians.count;
  last_.visible_anchors = r.decoder.visible_anchors();
  last_.anchor = r.gaussians.anchor;
  last_.slot = r.gaussians.slot;
  last_.opacity.assign(r.gaussians.opacity.begin(), r.gaussians.opacity.end());
  last_.mean2d_gradient.assign(g.mean2d_norm.begin(), g.mean2d_norm.end());
  last_.drawn = r.rasterizer.visible();
  return true;
}

template bool Stage1ViewCost::EvaluateAs<float>(double const* const*, double*, double**) const;
template bool Stage1ViewCost::EvaluateAs<double>(double const* const*, double*, double**) const;

}  // namespace sg
