// The stage-1 objective of one training view as a Ceres cost over the stage-1 tensors
// (AnchorModel::TensorNames, block order): L_stage1 = sum_l weight_l L_l of the configured loss
// plugins (paper eq. 2: L_RGB + lambda_Ins L_Ins + lambda_Hier L_Hier), in the scalar-objective
// form. One rasterisation (RGB + g + h) and one backward serve all the losses of the view.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/model/anchor_model.h"
#include "losses/costs/scalar_objective_cost.h"
#include "losses/plugins/view_loss.h"
#include "rasterizer/rasterizer.h"

namespace sg {

class Stage1ViewCost : public ScalarObjectiveCost {
 public:
  struct Term {
    const ViewLoss* loss = nullptr;  // not owned
    double weight = 1.0;
  };
  struct Options {
    std::array<float, 3> background{1, 1, 1};
    // Render in double: slow, for numeric gradient checks (ceres::GradientChecker) only.
    bool double_precision = false;
    // Pixels of the view the feature-map losses take per step (stage1.contrastive_pixels), drawn
    // afresh each step (set_step); 0: every pixel.
    int64_t feature_pixels = 0;
  };
  // What the last evaluation with gradients saw, for logging and Scaffold-GS's statistics.
  struct Evaluation {
    std::vector<double> term_values;  // unweighted, per term
    double psnr = 0;
    int gaussians = 0;
    std::vector<int> visible_anchors;    // in the frustum
    std::vector<int> anchor, slot;       // per neural Gaussian
    std::vector<float> opacity;          // per neural Gaussian, tanh opacity
    std::vector<float> mean2d_gradient;  // per neural Gaussian, |dL/d 2D mean| in NDC (3DGS)
    std::vector<uint8_t> drawn;          // per neural Gaussian: reached a tile (radii > 0)
  };

  // `target` and `masks` (null without SAM masks) must outlive the cost.
  Stage1ViewCost(const AnchorModelOptions& sizes, int num_anchors,
                 const raster::RasterCamera& camera, const std::vector<float>* target,
                 const MaskHierarchy* masks, std::vector<Term> terms, const Options& options);

  static std::vector<int32_t> BlockSizes(const AnchorModelOptions& sizes, int num_anchors);
  bool renders_segmentation() const { return segmentation_; }
  // The step the next evaluations belong to: it seeds the feature sample, so a step repeated from
  // the same parameters (a resumed run, a numeric gradient check) takes the same pixels.
  void set_step(int64_t step) { step_ = step; }
  PixelSample feature_sample() const;
  const Evaluation& last() const { return last_; }

 protected:
  bool EvaluateObjective(double const* const* parameters, double* objective,
                         double** gradients) const override;

 private:
  template <typename S>
  bool EvaluateAs(double const* const* parameters, double* objective, double** gradients) const;

  AnchorModelOptions sizes_;
  int num_anchors_;
  raster::RasterCamera camera_;
  const std::vector<float>* target_;
  const MaskHierarchy* masks_;
  std::vector<Term> terms_;
  std::vector<std::string> phase_names_;  // per term, "loss <name>"
  Options options_;
  bool segmentation_ = false;
  bool sample_in_render_ = false;  // every feature-map loss reads the sample alone
  int64_t step_ = 0;
  mutable Evaluation last_;
};

}  // namespace sg
