#include "losses/plugins/contrastive_losses.h"

#include <algorithm>
#include <type_traits>
#include <vector>

#include "core/config/config.h"
#include "core/error.h"

namespace sg {

std::unique_ptr<ViewLoss> ContrastiveViewLoss::FromConfig(Field field, const Config& config) {
  const bool instance = field == Field::kInstance;
  const std::string prefix = instance ? "stage1.ins_" : "stage1.hier_";
  ContrastiveOptions o;
  o.weight = config.GetDouble(instance ? "stage1.lambda_ins" : "stage1.lambda_hier");
  o.temperature_min = config.GetDouble(prefix + "temperature_min");
  o.temperature_max = config.GetDouble(prefix + "temperature_max");
  if (!instance) o.level_weight_base = config.GetDouble("stage1.hier_level_weight_base");
  o.double_precision = config.GetString("stage1.contrastive_precision") == "double";
  if (o.temperature_min > o.temperature_max)
    throw Error(prefix + "temperature_min", "is above " + prefix + "temperature_max");
  return std::make_unique<ContrastiveViewLoss>(field, o);
}

const std::string& ContrastiveViewLoss::name() const {
  static const std::string kInstanceName = "instance_contrastive",
                           kHierarchicalName = "hierarchical_contrastive";
  return field_ == Field::kInstance ? kInstanceName : kHierarchicalName;
}

template <typename S>
double ContrastiveViewLoss::Compute(const ViewRender<S>& r, const ViewSupervision& s, double weight,
                                    ViewRenderGradient<S>* gradient) const {
  if (!s.masks) throw Error(name(), "needs SAM masks, and the view has none");
  const MaskHierarchy& masks = *s.masks;
  if (masks.instance_ids.rows != r.height || masks.instance_ids.cols != r.width)
    throw Error(name(), "mask hierarchy size differs from the render");
  const bool instance = field_ == Field::kInstance;
  const S* map = instance ? r.instance : r.hierarchical;
  if (!map) throw Error(name(), "needs the segmentation feature field rendered");
  ContrastiveGroups groups;
  groups.group_of_pixel = (instance ? masks.instance_ids : masks.patch_ids).ptr<int32_t>();
  groups.num_groups = instance ? masks.num_instances : masks.num_patches;
  groups.levels =
      instance ? SingleLevels(masks.num_instances) : CorrelationLevels(masks.correlation);
  groups.level_weight_base = options_.level_weight_base;
  groups.temperature_min = options_.temperature_min;
  groups.temperature_max = options_.temperature_max;
  groups.sample = r.feature_sample;
  S* d_map = gradient ? (instance ? gradient->instance : gradient->hierarchical) : nullptr;
  const int dim = instance ? r.instance_dim : r.hierarchical_dim;
  if (!options_.double_precision || std::is_same_v<S, double>)
    return ContrastiveLoss(map, dim, r.pixels(), groups, weight, d_map);
  // The features and their gradient through double.
  const size_t n = static_cast<size_t>(dim) * r.pixels();
  const std::vector<double> features(map, map + n);
  std::vector<double> d_features(d_map ? n : 0, 0.0);
  const double loss = ContrastiveLoss(features.data(), dim, r.pixels(), groups, weight,
                                      d_map ? d_features.data() : nullptr);
  for (size_t k = 0; k < d_features.size(); ++k) d_map[k] += static_cast<S>(d_features[k]);
  return loss;
}

template double ContrastiveViewLoss::Compute(const ViewRender<float>&, const ViewSupervision&,
                                             double, ViewRenderGradient<float>*) const;
template double ContrastiveViewLoss::Compute(const ViewRender<double>&, const ViewSupervision&,
                                             double, ViewRenderGradient<double>*) const;

}  // namespace sg
