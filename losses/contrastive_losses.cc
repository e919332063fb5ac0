#include "losses/contrastive_losses.h"

#include "core/config/config.h"
#include "core/error.h"

namespace sg {
namespace {

template <typename S>
const MaskHierarchy& RequireMasks(const ViewSupervision& s, const ViewRender<S>& r, const std::string& loss) {
  if (!s.masks) throw Error(loss, "needs SAM masks, and the view has none");
  if (s.masks->instance_ids.rows != r.height || s.masks->instance_ids.cols != r.width)
    throw Error(loss, "mask hierarchy size differs from the render");
  return *s.masks;
}

template <typename S>
const S* RequireMap(const S* map, const std::string& loss) {
  if (!map) throw Error(loss, "needs the segmentation feature field rendered");
  return map;
}

}  // namespace

std::unique_ptr<ViewLoss> InstanceContrastiveLoss::FromConfig(const Config& config) {
  ContrastiveOptions o;
  o.weight = config.GetDouble("stage1.lambda_ins");
  o.temperature_min = config.GetDouble("stage1.ins_temperature_min");
  o.temperature_max = config.GetDouble("stage1.ins_temperature_max");
  if (o.temperature_min > o.temperature_max)
    throw Error("stage1.ins_temperature_min", "is above stage1.ins_temperature_max");
  return std::make_unique<InstanceContrastiveLoss>(o);
}

std::unique_ptr<ViewLoss> HierarchicalContrastiveLoss::FromConfig(const Config& config) {
  ContrastiveOptions o;
  o.weight = config.GetDouble("stage1.lambda_hier");
  o.temperature_min = config.GetDouble("stage1.hier_temperature_min");
  o.temperature_max = config.GetDouble("stage1.hier_temperature_max");
  o.level_weight_base = config.GetDouble("stage1.hier_level_weight_base");
  if (o.temperature_min > o.temperature_max)
    throw Error("stage1.hier_temperature_min", "is above stage1.hier_temperature_max");
  return std::make_unique<HierarchicalContrastiveLoss>(o);
}

const std::string& InstanceContrastiveLoss::name() const {
  static const std::string kName = "instance_contrastive";
  return kName;
}

const std::string& HierarchicalContrastiveLoss::name() const {
  static const std::string kName = "hierarchical_contrastive";
  return kName;
}

template <typename S>
double InstanceContrastiveLoss::Compute(const ViewRender<S>& r, const ViewSupervision& s, double weight,
                                        ViewRenderGradient<S>* gradient) const {
  const MaskHierarchy& masks = RequireMasks(s, r, name());
  ContrastiveGroups groups;
  groups.group_of_pixel = masks.instance_ids.ptr<int32_t>();
  groups.num_groups = masks.num_instances;
  groups.levels = SingleLevels(masks.num_instances);
  groups.temperature_min = options_.temperature_min;
  groups.temperature_max = options_.temperature_max;
  return ContrastiveLoss(RequireMap(r.instance, name()), r.instance_dim, r.pixels(), groups, weight,
                         gradient ? gradient->instance : nullptr);
}

template <typename S>
double HierarchicalContrastiveLoss::Compute(const ViewRender<S>& r, const ViewSupervision& s, double weight,
                                            ViewRenderGradient<S>* gradient) const {
  const MaskHierarchy& masks = RequireMasks(s, r, name());
  ContrastiveGroups groups;
  groups.group_of_pixel = masks.patch_ids.ptr<int32_t>();
  groups.num_groups = masks.num_patches;
  groups.levels = CorrelationLevels(masks.correlation);
  groups.level_weight_base = options_.level_weight_base;
  groups.temperature_min = options_.temperature_min;
  groups.temperature_max = options_.temperature_max;
  return ContrastiveLoss(RequireMap(r.hierarchical, name()), r.hierarchical_dim, r.pixels(), groups,
                         weight, gradient ? gradient->hierarchical : nullptr);
}

#define SG_INSTANTIATE(Loss, S) \
  template double Loss::Compute(const ViewRender<S>&, const ViewSupervision&, double, ViewRenderGradient<S>*) const;
SG_INSTANTIATE(InstanceContrastiveLoss, float)
SG_INSTANTIATE(InstanceContrastiveLoss, double)
SG_INSTANTIATE(HierarchicalContrastiveLoss, float)
SG_INSTANTIATE(HierarchicalContrastiveLoss, double)
#undef SG_INSTANTIATE

}  // namespace sg
