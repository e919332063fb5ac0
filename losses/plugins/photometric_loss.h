// L_RGB of stage 1 (Scaffold-GS): (1 - lambda) L1 + lambda (1 - SSIM) of the rendered RGB against
// the view's image, plus lambda_volume times the mean over the drawn neural Gaussians of the
// product of their three scales (Scaffold-GS's scaling regulariser, 0.01).
#pragma once

#include "losses/kernels/image_losses.h"
#include "losses/plugins/view_loss.h"

namespace sg {

class PhotometricViewLoss : public ViewLossOf<PhotometricViewLoss> {
 public:
  struct Options {
    PhotometricOptions image;
    double lambda_volume = 0.01;
  };
  explicit PhotometricViewLoss(const Options& options) : options_(options) {}
  static std::unique_ptr<ViewLoss> FromConfig(
      const Config& config);  // stage1.lambda_ssim, lambda_volume

  const std::string& name() const override;

  template <typename S>
  double Compute(const ViewRender<S>& render, const ViewSupervision& supervision, double weight,
                 ViewRenderGradient<S>* gradient) const;

 private:
  Options options_;
};

}  // namespace sg
