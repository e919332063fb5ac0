// Image-space losses of 3DGS on planar images (channels x height x width, each channel a row-major
// plane, as the rasterizer renders them): the value and, optionally, its analytic gradient with
// respect to the rendered image, for the rasterizer's backward pass.
//
// Templated on the pixel scalar like the rasterizer: float is the training path (window sums in
// float, as 3DGS computes them); double exists for numeric gradient checks with tiny steps. In
// both, per-pixel SSIM terms and every image-wide sum are double.
//
// Every function checks its inputs (non-null data, sizes > 0, equal shapes, finite values) and
// throws sg::Error naming the argument. Values are expected in about [0, 1]: in float, |x| beyond
// ~1e19 overflows the window sums of x². Work is spread over rows with TBB; image-wide sums are
// taken per row and added in row order, so results are bit-identical whatever the number of
// threads.
#pragma once

#include <cstdint>
#include <vector>

namespace sg {

// A read-only view of a planar image.
template <typename S>
struct BasicPlanarImage {
  const S* data = nullptr;
  int channels = 0, height = 0, width = 0;

  int64_t size() const { return int64_t{channels} * height * width; }
};
using PlanarImage = BasicPlanarImage<float>;

// SSIM of 3DGS utils/loss_utils.py ssim(): a normalised Gaussian window applied per channel as a
// "same"-size correlation with zero padding of window / 2 (conv2d padding=window//2).
struct SsimOptions {
  int window = 11;          // odd window side (3DGS window_size)
  double sigma = 1.5;       // standard deviation of the Gaussian window, in pixels
  double c1 = 0.01 * 0.01;  // (K1 L)^2 with K1 = 0.01 and dynamic range L = 1
  double c2 = 0.03 * 0.03;  // (K2 L)^2 with K2 = 0.03
};

// The 3DGS training loss (train.py): (1 - lambda_ssim) L1 + lambda_ssim (1 - SSIM).
struct PhotometricOptions {
  double lambda_ssim = 0.2;  // 3DGS opt.lambda_dssim, in [0, 1]
  SsimOptions ssim;
};

// When `gradient` is non-null it is resized to rendered.size() and filled with the derivative
// with respect to `rendered` (unspecified if the function throws). Defined for S = float, double.

// Mean absolute difference over all values (3DGS l1_loss). The gradient is sign(x - y) / n, 0 at
// ties (as torch.abs).
template <typename S>
double L1Loss(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target,
              std::vector<S>* gradient = nullptr);

// Mean of the SSIM map over all channels and pixels; the gradient is taken through the window sums
// (the adjoint of a zero-padded "same" correlation with a symmetric kernel is that correlation).
template <typename S>
double Ssim(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target,
            const SsimOptions& options = {}, std::vector<S>* gradient = nullptr);

// (1 - lambda) L1 + lambda (1 - SSIM) in one pass, clamped at 0 against rounding (SSIM <= 1
// mathematically), so that it can feed a ScalarObjectiveCost.
template <typename S>
double PhotometricLoss(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target,
                       const PhotometricOptions& options = {}, std::vector<S>* gradient = nullptr);

// 10 log10(1 / MSE) in dB for images in [0, 1], MSE over all values (3DGS metrics.py on one
// image); +infinity when the images are equal.
template <typename S>
double Psnr(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target);

}  // namespace sg
