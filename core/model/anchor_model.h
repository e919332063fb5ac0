// The stage-1 model (Scaffold-GS anchors with the paper's segmentation field) in a parameter
// store. Per anchor i: position x_i (fixed), k offsets, geometry feature f^g, 6-d log-scaling and
// segmentation feature f^s; shared decoders: opacity, covariance and colour MLPs on
// [f^g, view direction, distance], and the instance and hierarchical decoders F_I, F_H on
// [f^s, x], each giving one feature per neural Gaussian.
#pragma once

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "core/model/mlp.h"
#include "core/optim/parameter_store.h"

namespace sg {

class Config;

struct AnchorModelOptions {
  int num_offsets = 10;       // k
  int feature_dim = 32;       // f^g
  int segmentation_dim = 32;  // f^s
  int instance_dim = 16;      // g per neural Gaussian
  int hierarchical_dim = 16;  // h per neural Gaussian
  int hidden = 32;            // every decoder's hidden layer
  double voxel_size = 0.0;    // 0: the median nearest-neighbour distance of the seed points
  static AnchorModelOptions FromConfig(const Config& config);  // stage1.* keys
};

struct AnchorModel {
  // Per-anchor tensors (rows = anchors), in the block order of Stage1ViewCost.
  static constexpr const char* kPosition = "anchor.position";          // N x 3, constant
  static constexpr const char* kOffsets = "anchor.offsets";            // N x 3k
  static constexpr const char* kFeature = "anchor.feature";            // N x |f^g|
  static constexpr const char* kScaling = "anchor.scaling";            // N x 6, log
  static constexpr const char* kSegmentation = "anchor.segmentation";  // N x |f^s|
  // Decoders (core/model/mlp.h names their four tensors).
  static constexpr const char* kMlpOpacity = "mlp_opacity";
  static constexpr const char* kMlpCov = "mlp_cov";
  static constexpr const char* kMlpColor = "mlp_color";
  static constexpr const char* kDecoderInstance = "decoder_instance";
  static constexpr const char* kDecoderHierarchical = "decoder_hierarchical";

  static std::vector<std::string> PerAnchorTensors();
  static std::vector<std::string> Decoders();
  // Every stage-1 tensor in block order: the per-anchor ones, then each decoder's four.
  static std::vector<std::string> TensorNames();
  // The decoders' shapes for these sizes, in Decoders() order: opacity (k), covariance (7k), colour
  // (3k) on [f^g, direction, distance]; F_I (k |g|) and F_H (k |h|) on [f^s, x].
  static std::vector<MlpShape> DecoderShapes(const AnchorModelOptions& options);

  static int Count(const ParameterStore& store);
  // The sizes a store was built with, read back from its tensors (voxel_size is left 0: the
  // checkpoint keeps it).
  static AnchorModelOptions ReadOptions(const ParameterStore& store);

  // Scaffold-GS create_from_pcd: anchors at the centres of the voxels holding seed points,
  // log-scaling log(sqrt(mean squared distance to the 3 nearest anchors)) in all six entries,
  // zero offsets and geometry features; f^s small random (so that the contrastive losses start
  // from distinct features); decoders as torch.nn.Linear initialises them. Returns the voxel size.
  static double Initialize(ParameterStore* store, const std::vector<Eigen::Vector3f>& points,
                           const AnchorModelOptions& options, std::mt19937_64& rng);
};

// Voxel centres (round(p / size) * size, as Scaffold-GS) of the distinct voxels holding points,
// in lexicographic voxel order.
std::vector<Eigen::Vector3f> VoxelizePoints(const std::vector<Eigen::Vector3f>& points,
                                            double size);

}  // namespace sg
