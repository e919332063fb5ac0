#include "losses/plugins/photometric_loss.h"

#include <cmath>

#include "core/config/config.h"
#include "core/error.h"

namespace sg {

std::unique_ptr<ViewLoss> PhotometricViewLoss::FromConfig(const Config& config) {
  Options o;
  o.image.lambda_ssim = config.GetDouble("stage1.lambda_ssim");
  o.lambda_volume = config.GetDouble("stage1.lambda_volume");
  return std::make_unique<PhotometricViewLoss>(o);
}

const std::string& PhotometricViewLoss::name() const {
  static const std::string kName = "photometric";
  return kName;
}

template <typename S>
double PhotometricViewLoss::Compute(const ViewRender<S>& r, const ViewSupervision& s, double weight,
                                    ViewRenderGradient<S>* gradient) const {
  if (!s.rgb || s.rgb->size() != size_t(3) * r.pixels())
    throw Error("photometric loss", "target image missing or of the wrong size");
  const std::vector<S> target(s.rgb->begin(), s.rgb->end());
  std::vector<S> d_image;
  double loss = PhotometricLoss(BasicPlanarImage<S>{r.rgb, 3, r.height, r.width},
                                BasicPlanarImage<S>{target.data(), 3, r.height, r.width},
                                options_.image, gradient && gradient->rgb ? &d_image : nullptr);
  if (gradient && gradient->rgb)
    for (size_t k = 0; k < d_image.size(); ++k)
      gradient->rgb[k] += static_cast<S>(weight) * d_image[k];
  if (options_.lambda_volume > 0 && r.gaussians > 0) {
    // mean_i prod_a exp(log_scale_ia); d/d log_scale_ia = prod_i / n.
    double volume = 0;
    const double scale = options_.lambda_volume / r.gaussians;
    for (int i = 0; i < r.gaussians; ++i) {
      const double v = std::exp(double(r.log_scales[3 * i]) + double(r.log_scales[3 * i + 1]) +
                                double(r.log_scales[3 * i + 2]));
      volume += v;
      if (gradient && gradient->log_scales)
        for (int a = 0; a < 3; ++a)
          gradient->log_scales[3 * i + a] += static_cast<S>(weight * scale * v);
    }
    loss += scale * volume;
  }
  return loss;
}

template double PhotometricViewLoss::Compute(const ViewRender<float>&, const ViewSupervision&,
                                             double, ViewRenderGradient<float>*) const;
template double PhotometricViewLoss::Compute(const ViewRender<double>&, const ViewSupervision&,
                                             double, ViewRenderGradient<double>*) const;

}  // namespace sg
