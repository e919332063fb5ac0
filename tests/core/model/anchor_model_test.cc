#include "core/model/anchor_model.h"

#include <gtest/gtest.h>

#include "core/model/anchor_growing.h"
#include "core/model/mlp.h"
#include "core/spatial/point_index.h"

namespace sg {
namespace {

TEST(AnchorModel, VoxelisesSeedPointsWithTheAutomaticVoxelSize) {
  // A 4 x 4 x 4 lattice of spacing 0.1 (median nearest distance 0.1), then with a copy of every
  // point 0.01 beside it (0.01).
  std::vector<Eigen::Vector3f> lattice;
  for (int x = 0; x < 4; ++x)
    for (int y = 0; y < 4; ++y)
      for (int z = 0; z < 4; ++z) lattice.emplace_back(0.1f * x, 0.1f * y, 0.1f * z);
  EXPECT_NEAR(MedianNearestNeighbourDistance(lattice), 0.1, 1e-6);
  std::vector<Eigen::Vector3f> points = lattice;
  for (const auto& p : lattice)
    points.push_back(p + Eigen::Vector3f(0.01f, 0, 0));  // jittered copies
  EXPECT_NEAR(MedianNearestNeighbourDistance(points), 0.01, 1e-6);

  ParameterStore store;
  std::mt19937_64 rng(0);
  AnchorModelOptions o;
  o.voxel_size = 0.1;
  EXPECT_DOUBLE_EQ(AnchorModel::Initialize(&store, points, o, rng), 0.1);
  EXPECT_EQ(AnchorModel::Count(store), 64);  // each jittered copy shares its lattice point's voxel
  const AnchorModelOptions back = AnchorModel::ReadOptions(store);
  EXPECT_EQ(back.num_offsets, 10);
  EXPECT_EQ(back.instance_dim, 16);
  EXPECT_EQ(store.Get("mlp_opacity.w1").rows, 36);        // [f^g (32), direction (3), distance (1)]
  EXPECT_EQ(store.Get("decoder_instance.w2").cols, 160);  // 16 per neural Gaussian
  // Scaffold-GS's initial log-scaling: log of the RMS distance to the 3 nearest anchors (0.1).
  EXPECT_NEAR(store.Get(AnchorModel::kScaling).at(21, 4), std::log(0.1), 1e-6);
}

TEST(AnchorGrowing, GrowsIntoEmptyVoxelsAndPrunesTransparentAnchors) {
  ParameterStore store;
  std::mt19937_64 rng(0);
  AnchorModelOptions o;
  o.num_offsets = 2;
  o.voxel_size = 0.1;
  AnchorModel::Initialize(&store, {{0, 0, 0}, {5, 0, 0}}, o, rng);
  const int positions = store.Index(AnchorModel::kPosition),
            offsets = store.Index(AnchorModel::kOffsets);
  // Anchor 0's slot 1 points 2 units away (offset x exp(scaling)) with a large gradient.
  TensorView off = store.Get(offsets), scaling = store.Get(AnchorModel::kScaling);
  for (int d = 0; d < 6; ++d) scaling.at(0, d) = 0.0;
  off.at(0, 3) = 2.0;
  store.Get(AnchorModel::kFeature).at(0, 5) = 0.7;
  const std::vector<int> visible = {0, 1}, anchor = {0, 0, 1}, slot = {0, 1, 0};
  const std::vector<float> opacity = {0.5f, 0.5f, 0.0001f}, gradient = {0.0f, 1.0f, 0.0f};
  const std::vector<uint8_t> drawn = {1, 1, 1};
  for (int step = 0; step < 10; ++step)
    AccumulateAnchorStatistics(&store, {&visible, &anchor, &slot, &opacity, &gradient, &drawn});
  AnchorAdjustOptions a;
  a.voxel_size = 0.1;
  a.levels = 3;
  a.min_visits = 8;  // slots need 4 draws, anchors 8 visits
  int grown = 0;
  for (int attempt = 0; attempt < 20 && grown == 0; ++attempt) {  // growing draws a coin per slot
    grown = AdjustAnchors(&store, a, rng).grown;
    if (grown == 0)
      for (int step = 0; step < 10; ++step)
        AccumulateAnchorStatistics(&store, {&visible, &anchor, &slot, &opacity, &gradient, &drawn});
  }
  ASSERT_GT(grown, 0);
  // Anchor 1 stayed nearly transparent over > 8 visits: pruned. The grown anchors sit near x = 2
  // and inherit anchor 0's features.
  const TensorView x = store.Get(positions);
  EXPECT_DOUBLE_EQ(x.at(0, 0), 0.0);
  for (int i = 1; i < x.rows; ++i) {
    EXPECT_NEAR(x.at(i, 0), 2.0, 0.8) << i;
    EXPECT_DOUBLE_EQ(store.Get(AnchorModel::kFeature).at(i, 5), 0.7);
    EXPECT_DOUBLE_EQ(store.Get(offsets).at(i, 3), 0.0);
  }
  for (int i = 0; i < x.rows; ++i) EXPECT_NE(x.at(i, 0), 5.0);
}

}  // namespace
}  // namespace sg
