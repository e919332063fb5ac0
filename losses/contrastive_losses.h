// The segmentation-field losses of stage 1, on the prototype contrast of losses/contrastive.h:
//   instance_contrastive:     L_Ins (paper eq. 1) on the instance feature map over the instance
//                             masks M of the view's SAM mask hierarchy;
//   hierarchical_contrastive: L_Hier (paper appendix, OmniSeg3D) on the hierarchical feature map
//                             over the part patches P, levels from the patch correlation.
#pragma once

#include "losses/contrastive.h"
#include "losses/view_loss.h"

namespace sg {

struct ContrastiveOptions {
  double weight = 1.0;  // lambda_Ins or lambda_Hier
  double temperature_min = 0.5, temperature_max = 1.0;
  double level_weight_base = 5.0;  // hierarchical only
};

class InstanceContrastiveLoss : public ViewLossOf<InstanceContrastiveLoss> {
 public:
  explicit InstanceContrastiveLoss(const ContrastiveOptions& options) : options_(options) {}
  static std::unique_ptr<ViewLoss> FromConfig(const Config& config);  // stage1.lambda_ins, ins_temperature_*

  const std::string& name() const override;
  bool needs_masks() const override { return true; }
  bool needs_segmentation_field() const override { return true; }
  double weight() const override { return options_.weight; }

  template <typename S>
  double Compute(const ViewRender<S>& render, const ViewSupervision& supervision, double weight,
                 ViewRenderGradient<S>* gradient) const;

 private:
  ContrastiveOptions options_;
};

class HierarchicalContrastiveLoss : public ViewLossOf<HierarchicalContrastiveLoss> {
 public:
  explicit HierarchicalContrastiveLoss(const ContrastiveOptions& options) : options_(options) {}
  static std::unique_ptr<ViewLoss> FromConfig(const Config& config);  // stage1.lambda_hier, hier_*

  const std::string& name() const override;
  bool needs_masks() const override { return true; }
  bool needs_segmentation_field() const override { return true; }
  double weight() const override { return options_.weight; }

  template <typename S>
  double Compute(const ViewRender<S>& render, const ViewSupervision& supervision, double weight,
                 ViewRenderGradient<S>* gradient) const;

 private:
  ContrastiveOptions options_;
};

}  // namespace sg
