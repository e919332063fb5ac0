// The vanilla 3DGS model in a parameter store: tensors means (N x 3), log_scales (N x 3),
// rotations (N x 4), opacity_logits (N x 1), sh_dc (N x 3) and, for SH degree > 0, sh_rest
// (N x 3(K-1)), in the block order of PhotometricCost. Initialisation, densification and pruning
// follow 3DGS's gaussian_model.py; conversion to and from the standard PLY.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "core/io/ply.h"
#include "core/optim/parameter_store.h"

namespace sg {

class Config;

struct GaussianModel {
  static constexpr const char* kMeans = "means";
  static constexpr const char* kLogScales = "log_scales";
  static constexpr const char* kRotations = "rotations";
  static constexpr const char* kOpacity = "opacity_logits";
  static constexpr const char* kShDc = "sh_dc";
  static constexpr const char* kShRest = "sh_rest";

  static std::vector<std::string> TensorNames(int max_sh_degree);
  static int Count(const ParameterStore& store);

  // 3DGS create_from_pcd: a Gaussian per point, colour as SH DC, isotropic scale from the mean
  // squared distance to the 3 nearest points, opacity 0.1, identity rotation.
  static void Initialize(ParameterStore* store, const std::vector<Eigen::Vector3f>& points,
                         const std::vector<Eigen::Vector3f>& colors, int max_sh_degree);
  static GaussianCloud ToCloud(const ParameterStore& store, int max_sh_degree);
  static void FromCloud(ParameterStore* store, const GaussianCloud& cloud);
};

struct DensifyOptions {
  double grad_threshold = 0.0002;  // 3DGS densify_grad_threshold (NDC units)
  double percent_dense = 0.01;     // 3DGS: clone if max scale <= this x extent, else split
  double min_opacity = 0.005;      // 3DGS: prune below
  double scene_extent = 1.0;       // 3DGS cameras_extent
  bool prune_large = false;        // after the first opacity reset: prune max scale > 0.1 extent

  // gaussians.densify_grad_threshold, percent_dense, prune_opacity; the extent is the scene's.
  static DensifyOptions FromConfig(const Config& config, double scene_extent);
};

struct DensifyResult {
  int cloned = 0, split = 0, pruned = 0;
};

// 3DGS densify_and_prune. `mean_grad` is the accumulated view-space gradient norm divided by the
// number of times each Gaussian was visible. Rows are appended and removed in the store (their
// companions, such as Adam's moments, follow).
DensifyResult DensifyAndPrune(ParameterStore* store, const std::vector<double>& mean_grad,
                              const DensifyOptions& options, std::mt19937_64& rng);

// 3DGS reset_opacity: opacity = min(opacity, 0.01), with its optimiser moments zeroed.
void ResetOpacity(ParameterStore* store, const std::vector<std::string>& moment_keys);

}  // namespace sg
