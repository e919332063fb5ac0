// Shared by the model and stage-1 cost tests: a small random stage-1 model in front of a small
// camera.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "core/model/anchor_model.h"
#include "core/optim/parameter_store.h"
#include "rasterizer/rasterizer.h"

namespace sg::testing {

// A handful of anchors 2.5 to 3.5 units in front of a 34 x 21 camera with tiny decoders and random
// features, offsets and scalings; the opacity decoder's bias is raised so most slots are drawn.
struct SmallStage1Model {
  raster::RasterCamera camera;
  AnchorModelOptions sizes;
  ParameterStore store;
  std::mt19937_64 rng;  // left where the model's draws end, for what a test draws next

  explicit SmallStage1Model(unsigned seed, int anchors = 6) : rng(seed) {
    camera.width = 34;
    camera.height = 21;
    camera.fx = camera.fy = 30;
    camera.cx = 17;
    camera.cy = 10.5f;
    sizes.num_offsets = 3;
    sizes.feature_dim = 4;
    sizes.segmentation_dim = 3;
    sizes.instance_dim = 3;
    sizes.hierarchical_dim = 2;
    sizes.hidden = 5;
    sizes.voxel_size = 0.01;
    std::uniform_real_distribution<double> u(-1, 1), unit(0, 1);
    std::normal_distribution<double> n(0, 1);
    std::vector<Eigen::Vector3f> points;
    for (int i = 0; i < anchors; ++i)
      points.emplace_back(float(0.7 * u(rng)), float(0.45 * u(rng)), float(2.5 + unit(rng)));
    AnchorModel::Initialize(&store, points, sizes, rng);
    auto randomise = [&](const char* name, double mean, double spread) {
      const TensorView t = store.Get(name);
      for (int64_t k = 0; k < t.size(); ++k) t.data[k] = mean + spread * n(rng);
    };
    randomise(AnchorModel::kOffsets, 0.0, 1.0);
    randomise(AnchorModel::kFeature, 0.0, 0.7);
    randomise(AnchorModel::kScaling, std::log(0.12), 0.2);
    randomise(AnchorModel::kSegmentation, 0.0, 0.7);
    for (int j = 0; j < sizes.num_offsets; ++j) store.Get("mlp_opacity.b2").data[j] += 0.8;
  }
  int anchors() const { return AnchorModel::Count(store); }
};

}  // namespace sg::testing
