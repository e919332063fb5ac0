// Stage-1 loss plugins. A loss sees one training view as rendered (RGB, the instance and
// hierarchical feature maps, the neural Gaussians drawn) and its supervision (image, SAM mask
// hierarchy), and returns its value with its gradient with respect to what was rendered.
// Stage1ViewCost sums the configured losses of a view, weighted, into one Ceres cost and runs a
// single backward pass through the rasterizer and the decoders for all of them: separate Ceres
// residual blocks would each need their own backward.
//
// Adding a loss: derive from ViewLossOf<YourLoss> with a `template <typename S> double
// Compute(const ViewRender<S>&, const ViewSupervision&, double weight, ViewRenderGradient<S>*)
// const`, register a factory in losses/plugins/loss_registry.cc, and name it in `stage1.losses`.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/mask_hierarchy.h"
#include "core/pixel_sample.h"

namespace sg {

class Config;

template <typename S>
struct ViewRender {
  int width = 0, height = 0;
  const S* rgb = nullptr;           // 3 x H x W, planar
  const S* instance = nullptr;      // instance_dim x H x W, or null without the segmentation field
  const S* hierarchical = nullptr;  // hierarchical_dim x H x W, or null
  int instance_dim = 0, hierarchical_dim = 0;
  // The pixels the feature-map losses take this step (stage1.contrastive_pixels; all of them when
  // all()). When every such loss reads_feature_sample(), the instance and hierarchical maps hold
  // values at these pixels only (0 elsewhere).
  PixelSample feature_sample;
  int gaussians = 0;              // neural Gaussians drawn
  const S* log_scales = nullptr;  // gaussians x 3
  int pixels() const { return width * height; }
};

struct ViewSupervision {
  const std::vector<float>* rgb = nullptr;  // 3 x H x W target in [0, 1]
  const MaskHierarchy* masks = nullptr;     // null when the scene has no SAM masks
};

// Buffers the losses add weight * dL/d(...) to; shapes as in ViewRender, null when not wanted.
template <typename S>
struct ViewRenderGradient {
  S* rgb = nullptr;
  S* instance = nullptr;
  S* hierarchical = nullptr;
  S* log_scales = nullptr;
};

class ViewLoss {
 public:
  virtual ~ViewLoss() = default;
  virtual const std::string& name() const = 0;
  // Losses that need SAM masks are skipped (with a notice) on scenes without them.
  virtual bool needs_masks() const { return false; }
  // Losses on the instance or hierarchical maps need the segmentation decoders rendered.
  virtual bool needs_segmentation_field() const { return false; }
  // True when the loss reads the feature maps only at ViewRender::feature_sample's pixels (and
  // adds gradients there only), so the render may blend the feature channels there alone.
  virtual bool reads_feature_sample() const { return false; }
  // The weight in L_stage1 (e.g. lambda_Ins), from the loss's config keys.
  virtual double weight() const { return 1.0; }

  // Returns L (unweighted) and, when `gradient` is non-null, adds weight * dL/d(render) to it.
  virtual double Evaluate(const ViewRender<float>& render, const ViewSupervision& supervision,
                          double weight, ViewRenderGradient<float>* gradient) const = 0;
  virtual double Evaluate(const ViewRender<double>& render, const ViewSupervision& supervision,
                          double weight, ViewRenderGradient<double>* gradient) const = 0;
};

// Implements both precisions with one template Derived::Compute<S>.
template <class Derived>
class ViewLossOf : public ViewLoss {
 public:
  double Evaluate(const ViewRender<float>& r, const ViewSupervision& s, double w,
                  ViewRenderGradient<float>* g) const final {
    return static_cast<const Derived*>(this)->Compute(r, s, w, g);
  }
  double Evaluate(const ViewRender<double>& r, const ViewSupervision& s, double w,
                  ViewRenderGradient<double>* g) const final {
    return static_cast<const Derived*>(this)->Compute(r, s, w, g);
  }
};

}  // namespace sg
