#include "losses/costs/photometric_cost.h"

#include <cmath>

#include "core/error.h"
#include "rasterizer/spherical_harmonics.h"

namespace sg {
namespace {

enum Block { kMeans, kLogScales, kRotations, kOpacity, kShDc, kShRest };

// The rasterizer's inputs, on huge pages (it reads them in scattered order).
template <typename S>
raster::HugeVector<S> ToScalar(const double* p, size_t n) {
  return raster::HugeVector<S>(p, p + n);
}

}  // namespace

std::vector<int32_t> PhotometricCost::BlockSizes(int count, int max_sh_degree) {
  std::vector<int32_t> sizes = {3 * count, 3 * count, 4 * count, count, 3 * count};
  if (max_sh_degree > 0) sizes.push_back(3 * count * (raster::ShCoefficients(max_sh_degree) - 1));
  return sizes;
}

PhotometricCost::PhotometricCost(int count, int max_sh_degree, const raster::RasterCamera& camera,
                                 std::vector<float> target, const Options& options)
    : ScalarObjectiveCost(BlockSizes(count, max_sh_degree)),
      count_(count),
      max_sh_degree_(max_sh_degree),
      active_sh_degree_(max_sh_degree),
      camera_(camera),
      target_(std::move(target)),
      options_(options) {
  if (max_sh_degree < 0 || max_sh_degree > 3)
    throw Error("PhotometricCost",
                "SH degree must be 0 to 3, got " + std::to_string(max_sh_degree));
  if (target_.size() != size_t(3) * camera.width * camera.height)
    throw Error("PhotometricCost", "target must be 3 x H x W for the camera's image size");
}

void PhotometricCost::set_active_sh_degree(int degree) {
  if (degree < 0 || degree > max_sh_degree_)
    throw Error("PhotometricCost", "active SH degree " + std::to_string(degree) + " outside 0.." +
                                       std::to_string(max_sh_degree_));
  active_sh_degree_ = degree;
}

bool PhotometricCost::EvaluateObjective(double const* const* parameters, double* objective,
                                        double** gradients) const {
  return options_.double_precision ? EvaluateAs<double>(parameters, objective, gradients)
                                   : EvaluateAs<float>(parameters, objective, gradients);
}

template <typename S>
bool PhotometricCost::EvaluateAs(double const* const* parameters, double* objective,
                                 double** gradients) const {
  const int N = count_, K = raster::ShCoefficients(max_sh_degree_);
  const raster::HugeVector<S> means = ToScalar<S>(parameters[kMeans], size_t(3) * N);
  const raster::HugeVector<S> scales = ToScalar<S>(parameters[kLogScales], size_t(3) * N);
  const raster::HugeVector<S> rotations = ToScalar<S>(parameters[kRotations], size_t(4) * N);
  const raster::HugeVector<S> logits = ToScalar<S>(parameters[kOpacity], size_t(N));
  // Interleave features_dc and features_rest into the (N, K, 3) layout the SH code reads.
  std::vector<S> sh(size_t(3) * K * N);
  for (int i = 0; i < N; ++i) {
    for (int c = 0; c < 3; ++c) sh[size_t(i) * K * 3 + c] = S(parameters[kShDc][3 * i + c]);
    for (int k = 0; k < 3 * (K - 1); ++k)
      sh[size_t(i) * K * 3 + 3 + k] = S(parameters[kShRest][size_t(i) * 3 * (K - 1) + k]);
  }

  // Colour from SH, seen from this camera's centre (-Rᵀ t).
  raster::BasicShInputs<S> sh_in{N, active_sh_degree_, max_sh_degree_, sh.data(), means.data(), {}};
  for (int k = 0; k < 3; ++k)
    sh_in.camera_center[k] = -(camera_.R[k] * camera_.t[0] + camera_.R[3 + k] * camera_.t[1] +
                               camera_.R[6 + k] * camera_.t[2]);
  raster::HugeVector<S> colors(size_t(3) * N);
  raster::EvaluateSh(sh_in, colors.data());

  raster::BasicRasterizer<S> rasterizer;
  raster::BasicRenderOutput<S> out;
  const S background[3] = {S(options_.background[0]), S(options_.background[1]),
                           S(options_.background[2])};
  rasterizer.Forward(
      camera_, {N, 3, means.data(), scales.data(), rotations.data(), logits.data(), colors.data()},
      {background, false}, &out);

  const std::vector<S> target(target_.begin(), target_.end());
  const BasicPlanarImage<S> rendered{out.image.data(), 3, camera_.height, camera_.width};
  const BasicPlanarImage<S> reference{target.data(), 3, camera_.height, camera_.width};
  std::vector<S> d_image;
  *objective = PhotometricLoss(rendered, reference, options_.loss, gradients ? &d_image : nullptr);
  if (!std::isfinite(*objective)) return false;
  if (!gradients) return true;
  psnr_ = Psnr(rendered, reference);

  raster::BasicGaussianGradients<S> g;
  rasterizer.Backward(d_image.data(), nullptr, nullptr, &g);
  std::vector<S> d_sh(sh.size());
  raster::EvaluateShBackward(sh_in, g.values.data(), d_sh.data(), g.means.data());
  mean2d_gradient_.assign(g.mean2d_norm.begin(), g.mean2d_norm.end());
  visible_ = rasterizer.visible();

  auto write = [&](int block, const auto& from) {
    if (gradients[block])
      for (size_t k = 0; k < from.size(); ++k) gradients[block][k] = static_cast<double>(from[k]);
  };
  write(kMeans, g.means);
  write(kLogScales, g.log_scales);
  write(kRotations, g.rotations);
  write(kOpacity, g.opacity_logits);
  for (int i = 0; i < N; ++i) {
    if (gradients[kShDc])
      for (int c = 0; c < 3; ++c) gradients[kShDc][3 * i + c] = double(d_sh[size_t(i) * K * 3 + c]);
    if (K > 1 && gradients[kShRest])
      for (int k = 0; k < 3 * (K - 1); ++k)
        gradients[kShRest][size_t(i) * 3 * (K - 1) + k] = double(d_sh[size_t(i) * K * 3 + 3 + k]);
  }
  return true;
}

template bool PhotometricCost::EvaluateAs<float>(double const* const*, double*, double**) const;
template bool PhotometricCost::EvaluateAs<double>(double const* const*, double*, double**) const;

}  // namespace sg
