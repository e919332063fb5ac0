// The segmentation-field losses of stage 1, on the prototype contrast of losses/contrastive.h:
//   instance_contrastive:     L_Ins (paper eq. 1) on the instance feature map over the instance
//                             masks M of the view's SAM mask hierarchy;
//   hierarchical_contrastive: L_Hier (paper appendix, OmniSeg3D) on the hierarchical feature map
//                             over the part patches P, levels from the patch correlation.
#pragma once

#include "losses/kernels/contrastive.h"
#include "losses/plugins/view_loss.h"

namespace sg {

struct ContrastiveOptions {
  double weight = 1.0;  // lambda_Ins or lambda_Hier
  double temperature_min = 0.5, temperature_max = 1.0;
  double level_weight_base = 5.0;  // hierarchical only
  bool double_precision = false;   // compute in double whatever the render's precision
};

class ContrastiveViewLoss : public ViewLossOf<ContrastiveViewLoss> {
 public:
  enum class Field { kInstance, kHierarchical };
  ContrastiveViewLoss(Field field, const ContrastiveOptions& options)
      : field_(field), options_(options) {}
  // stage1.lambda_ins and ins_temperature_*, or stage1.lambda_hier, hier_temperature_* and
  // hier_level_weight_base; stage1.contrastive_precision for both. The pixels it takes are the
  // render's feature sample (stage1.contrastive_pixels).
  static std::unique_ptr<ViewLoss> FromConfig(Field field, const Config& config);

  const std::string& name() const override;
  bool needs_masks() const override { return true; }
  bool needs_segmentation_field() const override { return true; }
  bool reads_feature_sample() const override { return true; }
  double weight() const override { return options_.weight; }

  template <typename S>
  double Compute(const ViewRender<S>& render, const ViewSupervision& supervision, double weight,
                 ViewRenderGradient<S>* gradient) const;

 private:
  Field field_;
  ContrastiveOptions options_;
};

}  // namespace sg
