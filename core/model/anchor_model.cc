#include "core/model/anchor_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "core/config/config.h"
#include "core/error.h"
#include "core/model/mlp.h"
#include "core/spatial/point_index.h"

namespace sg {

AnchorModelOptions AnchorModelOptions::FromConfig(const Config& config) {
  AnchorModelOptions o;
  o.num_offsets = static_cast<int>(config.GetInt("stage1.num_offsets"));
  o.feature_dim = static_cast<int>(config.GetInt("stage1.geometry_feature_dim"));
  o.segmentation_dim = static_cast<int>(config.GetInt("stage1.segmentation_feature_dim"));
  o.instance_dim = static_cast<int>(config.GetInt("stage1.instance_dim"));
  o.hierarchical_dim = static_cast<int>(config.GetInt("stage1.hier_dim"));
  o.hidden = static_cast<int>(config.GetInt("stage1.mlp_hidden"));
  o.voxel_size = config.GetDouble("stage1.voxel_size");
  return o;
}

std::vector<std::string> AnchorModel::PerAnchorTensors() {
  return {kPosition, kOffsets, kFeature, kScaling, kSegmentation};
}

std::vector<std::string> AnchorModel::Decoders() {
  return {kMlpOpacity, kMlpCov, kMlpColor, kDecoderInstance, kDecoderHierarchical};
}

std::vector<std::string> AnchorModel::TensorNames() {
  std::vector<std::string> names = PerAnchorTensors();
  for (const std::string& d : Decoders())
    for (const std::string& t : MlpTensorNames(d)) names.push_back(t);
  return names;
}

std::vector<MlpShape> AnchorModel::DecoderShapes(const AnchorModelOptions& o) {
  const int k = o.num_offsets, geometry_in = o.feature_dim + 4,
            segmentation_in = o.segmentation_dim + 3;
  return {{geometry_in, o.hidden, k},
          {geometry_in, o.hidden, 7 * k},
          {geometry_in, o.hidden, 3 * k},
          {segmentation_in, o.hidden, k * o.instance_dim},
          {segmentation_in, o.hidden, k * o.hierarchical_dim}};
}

int AnchorModel::Count(const ParameterStore& store) { return store.Get(kPosition).rows; }

AnchorModelOptions AnchorModel::ReadOptions(const ParameterStore& store) {
  AnchorModelOptions o;
  o.num_offsets = store.Get(kOffsets).cols / 3;
  o.feature_dim = store.Get(kFeature).cols;
  o.segmentation_dim = store.Get(kSegmentation).cols;
  o.hidden = ReadMlpShape(store, kMlpOpacity).hidden;
  const int k = o.num_offsets;
  o.instance_dim = ReadMlpShape(store, kDecoderInstance).out / k;
  o.hierarchical_dim = ReadMlpShape(store, kDecoderHierarchical).out / k;
  const std::vector<std::string> decoders = Decoders();
  const std::vector<MlpShape> expected = DecoderShapes(o);
  bool fits = store.Get(kOffsets).cols == 3 * k && store.Get(kScaling).cols == 6;
  for (size_t d = 0; d < decoders.size(); ++d) {
    const MlpShape got = ReadMlpShape(store, decoders[d]);
    fits = fits && got.in == expected[d].in && got.hidden == expected[d].hidden &&
           got.out == expected[d].out;
  }
  if (!fits)
    throw Error("anchor model",
                "tensor shapes do not fit one another (k = " + std::to_string(k) + ")");
  for (const std::string& t : PerAnchorTensors())
    if (store.Get(t).rows != store.Get(kPosition).rows)
      throw Error(t, "has " + std::to_string(store.Get(t).rows) + " rows for " +
                         std::to_string(store.Get(kPosition).rows) + " anchors");
  return o;
}

std::vector<Eigen::Vector3f> VoxelizePoints(const std::vector<Eigen::Vector3f>& points,
                                            double size) {
  if (!(size > 0)) throw Error("stage1.voxel_size", "must be > 0");
  std::map<std::array<int64_t, 3>, bool> voxels;
  for (const Eigen::Vector3f& p : points) {
    std::array<int64_t, 3> key;
    for (int a = 0; a < 3; ++a) key[a] = static_cast<int64_t>(std::llround(p[a] / size));
    voxels[key] = true;
  }
  std::vector<Eigen::Vector3f> centres;
  centres.reserve(voxels.size());
  for (const auto& [key, unused] : voxels)
    centres.emplace_back(static_cast<float>(key[0] * size), static_cast<float>(key[1] * size),
                         static_cast<float>(key[2] * size));
  return centres;
}

double AnchorModel::Initialize(ParameterStore* store, const std::vector<Eigen::Vector3f>& points,
                               const AnchorModelOptions& o, std::mt19937_64& rng) {
  if (points.empty()) throw Error("stage 1", "no seed points to place anchors at");
  double voxel = o.voxel_size;
  if (voxel <= 0) voxel = MedianNearestNeighbourDistance(points);
  if (!(voxel > 0)) throw Error("stage1.voxel_size", "the seed points coincide; set a voxel size");
  const std::vector<Eigen::Vector3f> anchors = VoxelizePoints(points, voxel);
  const int n = static_cast<int>(anchors.size()), k = o.num_offsets;

  std::vector<double> position(size_t(3) * n), scaling(size_t(6) * n),
      segmentation(size_t(o.segmentation_dim) * n);
  const std::vector<double> d2 = MeanSquaredNeighbourDistance(anchors);
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) position[3 * i + a] = anchors[i][a];
    std::fill_n(&scaling[6 * i], 6, std::log(std::sqrt(d2[i])));
  }
  std::normal_distribution<double> normal(0.0, 0.1);
  for (double& v : segmentation) v = normal(rng);
  store->Add(kPosition, n, 3, position);
  store->Add(kOffsets, n, 3 * k);
  store->Add(kFeature, n, o.feature_dim);
  store->Add(kScaling, n, 6, scaling);
  store->Add(kSegmentation, n, o.segmentation_dim, segmentation);
  const std::vector<std::string> decoders = Decoders();
  const std::vector<MlpShape> shapes = DecoderShapes(o);
  for (size_t d = 0; d < decoders.size(); ++d) AddMlp(store, decoders[d], shapes[d], rng);
  return voxel;
}

}  // namespace sg
