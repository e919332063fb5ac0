// The 3DGS photometric objective of one view, (1 - λ) L1 + λ (1 - SSIM) of the splatted RGB
// against the view's image, as a Ceres cost over the Gaussians' parameter blocks, with analytic
// Jacobians (rasterizer and SH backward) in the scalar-objective form.
//
// Parameter blocks, in this order: means (N x 3), log_scales (N x 3), rotations (N x 4, w x y z),
// opacity_logits (N), sh_dc (N x 3) and, for SH degree > 0, sh_rest (N x (K - 1) x 3 with
// K = (max_sh_degree + 1)²): the 3DGS features_dc / features_rest, which train at different rates.
#pragma once

#include <array>
#include <vector>

#include "losses/costs/scalar_objective_cost.h"
#include "losses/kernels/image_losses.h"
#include "rasterizer/rasterizer.h"

namespace sg {

class PhotometricCost : public ScalarObjectiveCost {
 public:
  struct Options {
    PhotometricOptions loss;
    std::array<float, 3> background{1, 1, 1};
    // Render in double: slow, for numeric gradient checks (ceres::GradientChecker) only.
    bool double_precision = false;
  };

  // `target`: the view's image, planar 3 x H x W in [0, 1].
  PhotometricCost(int count, int max_sh_degree, const raster::RasterCamera& camera,
                  std::vector<float> target, const Options& options);

  static std::vector<int32_t> BlockSizes(int count, int max_sh_degree);

  // 3DGS raises the SH degree in use during training (every 1000 iterations).
  void set_active_sh_degree(int degree);

  // From the last evaluation with gradients: |dL/d(2D mean)| per Gaussian (for densification),
  // and the PSNR of the render. Evaluate is not thread-safe: one view's cost is evaluated by one
  // thread at a time (the rasterizer inside is already parallel).
  const std::vector<float>& last_mean2d_gradient() const { return mean2d_gradient_; }
  const std::vector<uint8_t>& last_visible() const { return visible_; }  // has tile pairs
  double last_psnr() const { return psnr_; }

 protected:
  bool EvaluateObjective(double const* const* parameters, double* objective,
                         double** gradients) const override;

 private:
  template <typename S>
  bool EvaluateAs(double const* const* parameters, double* objective, double** gradients) const;

  int count_, max_sh_degree_, active_sh_degree_;
  raster::RasterCamera camera_;
  std::vector<float> target_;
  Options options_;
  mutable std::vector<float> mean2d_gradient_;
  mutable std::vector<uint8_t> visible_;
  mutable double psnr_ = 0;
};

}  // namespace sg
