#include "core/model/superg_set.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/model/anchor_model.h"
#include "tests/expect_error.h"
#include "tests/small_stage1_model.h"

namespace sg {
namespace {

using testing::ExpectError;

RowMatrix<float> Rows(int rows, int cols, const std::vector<float>& values) {
  RowMatrix<float> m(rows, cols);
  for (int k = 0; k < rows * cols; ++k) m.data()[k] = values[static_cast<size_t>(k)];
  return m;
}

TEST(MakeSuperGSet, CentresAreMeanPositionsAndFeaturesNormalisedSums) {
  // SuperG 0 holds anchors 0 and 2, SuperG 1 anchors 1, 3 and 4.
  const std::vector<int> of_anchor = {0, 1, 0, 1, 1};
  const RowMatrix<float> positions = Rows(5, 3, {0, 0, 0, 0, 3, 0, 2, 0, 0, 0, 0, 3, 0, 0, 0});
  AnchorSegmentation f;
  f.instance = Rows(5, 2, {1, 0, 3, 4, 0, 1, 0, 0, 0, 0});
  f.hierarchical = Rows(5, 2, {0, -2, 0, 1, 0, -1, 1, 0, 1, 0});
  const SuperGSet s = MakeSuperGSet(of_anchor, 2, positions, f);
  EXPECT_EQ(s.num_superg, 2);
  // Centres: ((0,0,0) + (2,0,0)) / 2 = (1,0,0); ((0,3,0) + (0,0,3) + 0) / 3 = (0,1,1).
  EXPECT_FLOAT_EQ(s.centres(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(s.centres(0, 1), 0.0f);
  EXPECT_FLOAT_EQ(s.centres(1, 1), 1.0f);
  EXPECT_FLOAT_EQ(s.centres(1, 2), 1.0f);
  // Instance: (1,0) + (0,1) -> (1,1)/sqrt 2; (3,4) + 0 + 0 -> (0.6, 0.8).
  EXPECT_FLOAT_EQ(s.instance(0, 0), std::sqrt(0.5f));
  EXPECT_FLOAT_EQ(s.instance(0, 1), std::sqrt(0.5f));
  EXPECT_FLOAT_EQ(s.instance(1, 0), 0.6f);
  EXPECT_FLOAT_EQ(s.instance(1, 1), 0.8f);
  // Hierarchical: (0,-2) + (0,-1) -> (0,-1); (0,1) + (1,0) + (1,0) -> (2,1)/sqrt 5.
  EXPECT_FLOAT_EQ(s.hierarchical(0, 1), -1.0f);
  EXPECT_FLOAT_EQ(s.hierarchical(1, 0), 2.0f / std::sqrt(5.0f));
  EXPECT_FLOAT_EQ(s.hierarchical(1, 1), 1.0f / std::sqrt(5.0f));
  // Before grouping, everything is one instance and one part.
  EXPECT_EQ(s.num_instances, 1);
  EXPECT_EQ(s.num_parts, 1);
  EXPECT_EQ(s.instance_of_superg, (std::vector<int>{0, 0}));
  EXPECT_EQ(s.AnchorsOf(), (std::vector<std::vector<int>>{{0, 2}, {1, 3, 4}}));
}

TEST(MakeSuperGSet, RejectsInconsistentAssignments) {
  const RowMatrix<float> positions = Rows(2, 3, {0, 0, 0, 1, 1, 1});
  AnchorSegmentation f;
  f.instance = f.hierarchical = Rows(2, 1, {1, 1});
  ExpectError([&] { MakeSuperGSet({0}, 1, positions, f); }, "SuperGSet", "differ in size");
  ExpectError([&] { MakeSuperGSet({0, 3}, 2, positions, f); }, "SuperGSet", "out of range");
  ExpectError([&] { MakeSuperGSet({0, 0}, 3, positions, f); }, "SuperG 1 has no anchors");
}

// Six SuperGs of one anchor each on the x axis at 0, 1, 3, 6, 10, 15: the gaps grow, so each
// one's nearest is its left neighbour (the first's is the second) and with graph_k = 1 the kNN
// graph is the chain 0-1-2-3-4-5.
SuperGSet Chain(const std::vector<float>& instance_angles_deg,
                const std::vector<float>& hierarchical_angles_deg) {
  const float x[6] = {0, 1, 3, 6, 10, 15};
  RowMatrix<float> positions = RowMatrix<float>::Zero(6, 3);
  AnchorSegmentation f;
  f.instance.resize(6, 2);
  f.hierarchical.resize(6, 2);
  for (int j = 0; j < 6; ++j) {
    positions(j, 0) = x[j];
    const float a = instance_angles_deg[j] * float(M_PI) / 180,
                h = hierarchical_angles_deg[j] * float(M_PI) / 180;
    f.instance.row(j) << std::cos(a), std::sin(a);
    f.hierarchical.row(j) << std::cos(h), std::sin(h);
  }
  return MakeSuperGSet({0, 1, 2, 3, 4, 5}, 6, positions, f);
}

TEST(GroupSuperGs, InstancesAreComponentsOfTheKnnGraphAndPartsSplitWithinThem) {
  // Instance features: 0, 1, 2 and 5 point one way, 3 and 4 at 90 degrees (cosine 0 < 0.8).
  // Hierarchical: 2 is 60 degrees off 0 and 1 (cosine 0.5 < 0.9); 3 and 4 agree.
  SuperGSet s = Chain({0, 0, 0, 90, 90, 0}, {0, 0, 60, 0, 0, 0});
  GroupingOptions o;
  o.graph_k = 1;
  GroupSuperGs(&s, o);
  // SuperG 5 is only linked to 4: alike as it is to 0-2, it is an instance of its own.
  EXPECT_EQ(s.instance_of_superg, (std::vector<int>{0, 0, 0, 1, 1, 2}));
  EXPECT_EQ(s.num_instances, 3);
  EXPECT_EQ(s.part_of_superg, (std::vector<int>{0, 0, 1, 2, 2, 3}));
  EXPECT_EQ(s.num_parts, 4);
  EXPECT_EQ(s.InstanceOfAnchor(), s.instance_of_superg);  // one anchor per SuperG
  EXPECT_EQ(s.PartOfAnchor(), s.part_of_superg);

  // With every SuperG linked to every other, 5 joins 0-2; parts follow the same graph restricted
  // to the instance, where 5 now links to 0 and 1 (hierarchical cosine 1).
  o.graph_k = 5;
  GroupSuperGs(&s, o);
  EXPECT_EQ(s.instance_of_superg, (std::vector<int>{0, 0, 0, 1, 1, 0}));
  EXPECT_EQ(s.part_of_superg, (std::vector<int>{0, 0, 1, 2, 2, 0}));
  EXPECT_EQ(s.num_parts, 3);

  // tau_ins below the cosine of 90 degrees (0) links everything into one instance.
  o.tau_ins = -0.5;
  GroupSuperGs(&s, o);
  EXPECT_EQ(s.num_instances, 1);
}

TEST(GroupSuperGs, MeanLinkageStopsAStraddlingSuperGFromJoiningTwoObjects) {
  // SuperG 0 at 0 degrees, 1 at 40 (between the objects), 2 at 90, on the chain 0-1-2; 3-5 point
  // at 180 degrees, an instance of their own. Single linkage at tau 0.6: cos 40 = 0.766 and
  // cos 50 = 0.643 on the two edges, one instance of 0-2.
  SuperGSet s = Chain({0, 40, 90, 180, 180, 180}, {0, 0, 0, 0, 0, 0});
  GroupingOptions o;
  o.graph_k = 1;
  o.tau_ins = 0.6;
  GroupSuperGs(&s, o);
  EXPECT_EQ(s.instance_of_superg, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  // Mean linkage merges the most similar pair first, (0, 1), whose mean direction is 20 degrees:
  // its cosine with 2 is cos 70 = 0.342 < 0.6, so 2 stays apart.
  o.linkage = "mean";
  GroupSuperGs(&s, o);
  EXPECT_EQ(s.instance_of_superg, (std::vector<int>{0, 0, 1, 2, 2, 2}));
  EXPECT_EQ(s.num_instances, 3);
  o.linkage = "median";
  ExpectError([&] { GroupSuperGs(&s, o); }, "query.grouping_linkage", "single or mean", "median");
}

TEST(SuperGTensors, RoundTripThroughTheStore) {
  testing::SmallStage1Model model(4, 8);
  const int n = model.anchors();
  ASSERT_EQ(n, 8);
  const AnchorSegmentation features = DecodeAnchorSegmentation(model.store);
  const TensorView x = model.store.Get(AnchorModel::kPosition);
  RowMatrix<float> positions(n, 3);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) positions(i, a) = static_cast<float>(x.at(i, a));
  SuperGSet s = MakeSuperGSet({0, 1, 2, 0, 1, 2, 3, 3}, 4, positions, features);
  s.instance_of_superg = {0, 1, 0, 1};
  s.part_of_superg = {0, 2, 1, 2};
  s.num_instances = 2;
  s.num_parts = 3;
  ParameterStore stage2;
  AddSuperGTensors(s, features, &stage2);
  EXPECT_EQ(stage2.Get("superg.of_anchor").rows, n);
  EXPECT_EQ(stage2.Get("superg.instance").rows, 4);
  EXPECT_EQ(stage2.Get("superg.anchor_hierarchical").cols, model.sizes.hierarchical_dim);

  const SuperGSet back = ReadSuperGSet(stage2, model.store);
  EXPECT_EQ(back.num_superg, 4);
  EXPECT_EQ(back.superg_of_anchor, s.superg_of_anchor);
  EXPECT_EQ(back.instance_of_superg, s.instance_of_superg);
  EXPECT_EQ(back.part_of_superg, s.part_of_superg);
  EXPECT_EQ(back.num_instances, 2);
  EXPECT_EQ(back.num_parts, 3);
  // Floats through doubles come back exactly, and the recomputed centres and features match.
  EXPECT_EQ(back.centres, s.centres);
  EXPECT_EQ(back.instance, s.instance);
  EXPECT_EQ(back.hierarchical, s.hierarchical);

  // A corrupt stage-2 store is an error naming the tensor.
  stage2.Get("superg.part").data[1] = 4;  // >= S
  ExpectError([&] { ReadSuperGSet(stage2, model.store); }, "superg.part",
              "value out of range at row 1");
  testing::SmallStage1Model other(5, 7);
  ExpectError([&] { ReadSuperGSet(stage2, other.store); }, "superg.of_anchor", "8 x 1 values");
}

// A soft association is kept beside the assignment; a store without one reads as hard.
TEST(SuperGTensors, SoftAssociationRoundTripsAndMustAgreeWithTheAssignment) {
  testing::SmallStage1Model model(4, 8);
  const AnchorSegmentation features = DecodeAnchorSegmentation(model.store);
  const RowMatrix<float> positions = RowMatrix<float>::Zero(8, 3);
  SuperGSet s = MakeSuperGSet({0, 1, 2, 0, 1, 2, 3, 3}, 4, positions, features);
  EXPECT_FALSE(s.soft);
  EXPECT_EQ(s.association.k, 1);
  EXPECT_EQ(s.association.Strongest(), s.superg_of_anchor);
  {
    ParameterStore hard;
    AddSuperGTensors(s, features, &hard);
    EXPECT_FALSE(hard.Has("superg.association"));
    const SuperGSet back = ReadSuperGSet(hard, model.store);
    EXPECT_FALSE(back.soft);
    EXPECT_EQ(back.association.superg, std::vector<int32_t>({0, 1, 2, 0, 1, 2, 3, 3}));
  }
  s.association.k = 2;
  s.association.superg = {0, 1, 1, 2, 2, -1, 0, 3, 1, 0, 2, 3, 3, 2, 3, -1};
  s.association.weight = {0.75f, 0.25f, 0.6f, 0.4f, 1,    0,    0.5f, 0.5f,
                          0.9f,  0.1f,  0.8f, 0.2f, 0.7f, 0.3f, 1,    0};
  s.soft = true;
  ParameterStore stage2;
  AddSuperGTensors(s, features, &stage2);
  const SuperGSet back = ReadSuperGSet(stage2, model.store);
  EXPECT_TRUE(back.soft);
  EXPECT_EQ(back.association.k, 2);
  EXPECT_EQ(back.association.superg, s.association.superg);
  EXPECT_EQ(back.association.weight, s.association.weight);

  stage2.Get("superg.association_weight").data[0] = 0.7;  // row 0 sums to 0.95
  ExpectError([&] { ReadSuperGSet(stage2, model.store); }, "superg.association",
              "weights of anchor 0 sum to");
  stage2.Get("superg.association_weight").data[0] = 0.75;
  stage2.Get("superg.association").data[2] = 2;  // anchor 1's strongest is then 2, not 1
  ExpectError([&] { ReadSuperGSet(stage2, model.store); }, "superg.association",
              "disagrees with superg.of_anchor");
  stage2.Get("superg.association").data[2] = 7;
  ExpectError([&] { ReadSuperGSet(stage2, model.store); }, "superg.association",
              "out of range at entry 2");
}

TEST(DecodeAnchorSegmentation, WeighsSlotsByOpacityOverTheViewpoints) {
  testing::SmallStage1Model model(6, 3);
  // Slot 2 never drawn (opacity decoder output far below zero): it must weigh nothing.
  model.store.Get("mlp_opacity.b2").data[2] = -50.0;
  const ParameterStore& store = model.store;
  const int k = model.sizes.num_offsets, Di = model.sizes.instance_dim;
  const TensorView x = store.Get(AnchorModel::kPosition), fg = store.Get(AnchorModel::kFeature),
                   fs = store.Get(AnchorModel::kSegmentation);
  auto decoder = [&](const char* name) {
    std::vector<const double*> t;
    for (const std::string& n : MlpTensorNames(name)) t.push_back(store.Get(n).data);
    return MlpWeights<double>(ReadMlpShape(store, name), t.data());
  };
  const Eigen::Vector3d viewpoints[2] = {{0, 0, 0}, {0.5, -0.2, 0.1}};
  const AnchorSegmentation uniform = DecodeAnchorSegmentation(store);
  const AnchorSegmentation weighted =
      DecodeAnchorSegmentation(store, {viewpoints[0], viewpoints[1]});
  for (int i = 0; i < model.anchors(); ++i) {
    RowMatrix<double> seg(1, fs.cols + 3), y, hidden;
    for (int c = 0; c < fs.cols; ++c) seg(0, c) = fs.at(i, c);
    for (int a = 0; a < 3; ++a) seg(0, fs.cols + a) = x.at(i, a);
    decoder(AnchorModel::kDecoderInstance).Forward(seg, &y, &hidden);
    // Slot weights: the mean over the viewpoints of max(0, tanh(opacity)).
    std::vector<double> w(k, 0.0);
    for (const Eigen::Vector3d& c : viewpoints) {
      RowMatrix<double> geo(1, fg.cols + 4), o, h;
      const Eigen::Vector3d u = Eigen::Vector3d(x.at(i, 0), x.at(i, 1), x.at(i, 2)) - c;
      for (int f = 0; f < fg.cols; ++f) geo(0, f) = fg.at(i, f);
      for (int a = 0; a < 3; ++a) geo(0, fg.cols + a) = u[a] / u.norm();
      geo(0, fg.cols + 3) = u.norm();
      decoder(AnchorModel::kMlpOpacity).Forward(geo, &o, &h);
      for (int j = 0; j < k; ++j) w[j] += std::max(0.0, std::tanh(o(0, j))) / 2;
    }
    EXPECT_EQ(w[2], 0.0);
    ASSERT_GT(w[0] + w[1], 0.0) << i;  // drawn somewhere, so the weights apply
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(Di), plain = Eigen::VectorXd::Zero(Di);
    for (int j = 0; j < k; ++j)
      for (int c = 0; c < Di; ++c) {
        mean[c] += w[j] * y(0, j * Di + c);
        plain[c] += y(0, j * Di + c);
      }
    mean.normalize();
    plain.normalize();
    for (int c = 0; c < Di; ++c) {
      EXPECT_NEAR(weighted.instance(i, c), mean[c], 1e-5) << i;
      EXPECT_NEAR(uniform.instance(i, c), plain[c], 1e-5) << i;
    }
    EXPECT_NEAR(weighted.hierarchical.row(i).norm(), 1.0f, 1e-5f);
  }
  // The weighting changed the features (slot 2 no longer counts).
  EXPECT_GT((weighted.instance - uniform.instance).norm(), 1e-3f);
}

}  // namespace
}  // namespace sg
