#include "core/model/neural_gaussians.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/model/stage1_renderer.h"
#include "tests/gradient_check.h"
#include "tests/small_stage1_model.h"

namespace sg {
namespace {

using testing::FunctionCost;
using testing::SmallStage1Model;

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// One decoder applied to one input row, with the weights read from the store.
std::vector<double> DecoderRow(const ParameterStore& store, const char* name,
                               const std::vector<double>& input) {
  std::vector<const double*> tensors;
  for (const std::string& t : MlpTensorNames(name)) tensors.push_back(store.Get(t).data);
  const MlpWeights<double> m(ReadMlpShape(store, name), tensors.data());
  RowMatrix<double> x(1, static_cast<Eigen::Index>(input.size())), y, hidden;
  for (size_t c = 0; c < input.size(); ++c) x(0, static_cast<Eigen::Index>(c)) = input[c];
  m.Forward(x, &y, &hidden);
  return std::vector<double>(y.data(), y.data() + y.size());
}

TEST(NeuralGaussianDecoder, DecodesEveryDrawnSlotAsTheHeaderDescribes) {
  SmallStage1Model s(1);
  // Slot 2 of every anchor far below zero opacity: those Gaussians must be dropped.
  s.store.Get("mlp_opacity.b2").data[2] -= 20.0;
  const std::vector<const double*> params = Stage1Parameters(s.store);
  NeuralGaussianDecoder<double> decoder;
  NeuralGaussians<double> g;
  decoder.Decode(s.sizes, s.anchors(), params.data(), s.camera, true, &g);
  const int k = s.sizes.num_offsets, F = s.sizes.feature_dim, Fs = s.sizes.segmentation_dim;
  const int Di = s.sizes.instance_dim, Dh = s.sizes.hierarchical_dim, C = 3 + Di + Dh;
  EXPECT_EQ(g.channels, C);
  ASSERT_EQ(decoder.visible_anchors().size(), static_cast<size_t>(s.anchors()));

  const TensorView x = s.store.Get(AnchorModel::kPosition),
                   off = s.store.Get(AnchorModel::kOffsets),
                   fg = s.store.Get(AnchorModel::kFeature), sc = s.store.Get(AnchorModel::kScaling),
                   fs = s.store.Get(AnchorModel::kSegmentation);
  int expected_count = 0, q = 0;
  for (int i = 0; i < s.anchors(); ++i) {
    // The camera sits at the origin: u = x.
    const double dist =
        std::sqrt(x.at(i, 0) * x.at(i, 0) + x.at(i, 1) * x.at(i, 1) + x.at(i, 2) * x.at(i, 2));
    std::vector<double> geometry, segmentation;
    for (int c = 0; c < F; ++c) geometry.push_back(fg.at(i, c));
    for (int a = 0; a < 3; ++a) geometry.push_back(x.at(i, a) / dist);
    geometry.push_back(dist);
    for (int c = 0; c < Fs; ++c) segmentation.push_back(fs.at(i, c));
    for (int a = 0; a < 3; ++a) segmentation.push_back(x.at(i, a));
    const std::vector<double> o = DecoderRow(s.store, AnchorModel::kMlpOpacity, geometry),
                              cov = DecoderRow(s.store, AnchorModel::kMlpCov, geometry),
                              rgb = DecoderRow(s.store, AnchorModel::kMlpColor, geometry),
                              ins =
                                  DecoderRow(s.store, AnchorModel::kDecoderInstance, segmentation),
                              hier = DecoderRow(s.store, AnchorModel::kDecoderHierarchical,
                                                segmentation);
    for (int j = 0; j < k; ++j) {
      if (o[j] <= 0) continue;
      ++expected_count;
      ASSERT_LT(q, g.count);
      // Gaussians come in anchor order, then slot order.
      ASSERT_EQ(g.anchor[q], i);
      ASSERT_EQ(g.slot[q], j);
      EXPECT_NEAR(g.opacity[q], std::tanh(o[j]), 1e-12);
      EXPECT_NEAR(Sigmoid(g.opacity_logits[q]), std::tanh(o[j]), 1e-12);
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(g.means[3 * q + a], x.at(i, a) + off.at(i, 3 * j + a) * std::exp(sc.at(i, a)),
                    1e-12);
        EXPECT_NEAR(std::exp(g.log_scales[3 * q + a]),
                    std::exp(sc.at(i, 3 + a)) * Sigmoid(cov[7 * j + a]), 1e-12);
        EXPECT_NEAR(g.values[C * q + a], Sigmoid(rgb[3 * j + a]), 1e-12);
      }
      for (int a = 0; a < 4; ++a) EXPECT_NEAR(g.rotations[4 * q + a], cov[7 * j + 3 + a], 1e-12);
      for (int c = 0; c < Di; ++c) EXPECT_NEAR(g.values[C * q + 3 + c], ins[j * Di + c], 1e-12);
      for (int c = 0; c < Dh; ++c)
        EXPECT_NEAR(g.values[C * q + 3 + Di + c], hier[j * Dh + c], 1e-12);
      ++q;
    }
  }
  EXPECT_EQ(g.count, expected_count);
  EXPECT_LT(g.count, k * s.anchors());  // slot 2 was dropped
  EXPECT_GE(g.count, s.anchors());      // and the others mostly drawn
  for (int n = 0; n < g.count; ++n) EXPECT_NE(g.slot[n], 2);

  // Without the segmentation field only RGB is decoded.
  NeuralGaussians<double> rgb_only;
  decoder.Decode(s.sizes, s.anchors(), params.data(), s.camera, false, &rgb_only);
  EXPECT_EQ(rgb_only.channels, 3);
  EXPECT_EQ(rgb_only.count, g.count);
}

TEST(NeuralGaussianDecoder, FloatPathAgreesWithDouble) {
  const SmallStage1Model s(2);
  const std::vector<const double*> params = Stage1Parameters(s.store);
  NeuralGaussianDecoder<double> dd;
  NeuralGaussianDecoder<float> df;
  NeuralGaussians<double> gd;
  NeuralGaussians<float> gf;
  dd.Decode(s.sizes, s.anchors(), params.data(), s.camera, true, &gd);
  df.Decode(s.sizes, s.anchors(), params.data(), s.camera, true, &gf);
  ASSERT_EQ(gd.count, gf.count);
  ASSERT_GT(gd.count, 0);
  for (size_t e = 0; e < gd.values.size(); ++e) EXPECT_NEAR(gf.values[e], gd.values[e], 1e-5);
  for (size_t e = 0; e < gd.means.size(); ++e) EXPECT_NEAR(gf.means[e], gd.means[e], 1e-5);
}

// L = sum over the Gaussians of fixed random weights times every attribute the rasterizer takes;
// the weights belong to (anchor, slot, attribute), so they follow a Gaussian whatever its index.
// With `segmentation` false the F_I and F_H blocks have no influence. `wrong_block` >= 0 scales
// that block's gradient by 1.02 (the negative control).
struct WeightedAttributes {
  SmallStage1Model model;
  bool segmentation = true;
  int wrong_block = -1;
  std::vector<double> weight;  // per anchor, slot: 3 + 3 + 4 + 1 + C
  int C = 0;

  WeightedAttributes(unsigned seed, bool segmentation_field)
      : model(seed), segmentation(segmentation_field) {
    C = 3 + (segmentation ? model.sizes.instance_dim + model.sizes.hierarchical_dim : 0);
    std::mt19937_64 rng(seed + 100);
    std::normal_distribution<double> n(0, 1);
    weight.resize(static_cast<size_t>(model.anchors()) * model.sizes.num_offsets * (11 + C));
    for (double& w : weight) w = n(rng);
  }
  std::vector<int> BlockSizes() const {
    std::vector<int> sizes;
    for (const std::string& name : AnchorModel::TensorNames())
      sizes.push_back(static_cast<int>(model.store.Get(name).size()));
    return sizes;
  }
  FunctionCost Cost() const {
    return FunctionCost(
        BlockSizes(), [this](const double* const* p, double* residual, double** jacobians) {
          NeuralGaussianDecoder<double> decoder;
          NeuralGaussians<double> g;
          decoder.Decode(model.sizes, model.anchors(), p, model.camera, segmentation, &g);
          const size_t n = static_cast<size_t>(g.count);
          std::vector<double> dm(3 * n), ds(3 * n), dr(4 * n), dop(n), dv(C * n);
          double loss = 0;
          for (size_t q = 0; q < n; ++q) {
            const double* w =
                &weight[(static_cast<size_t>(g.anchor[q]) * model.sizes.num_offsets + g.slot[q]) *
                        (11 + C)];
            auto add = [&](double value, double weight_value, double* gradient) {
              loss += weight_value * value;
              *gradient = weight_value;
            };
            for (int a = 0; a < 3; ++a) add(g.means[3 * q + a], w[a], &dm[3 * q + a]);
            for (int a = 0; a < 3; ++a) add(g.log_scales[3 * q + a], w[3 + a], &ds[3 * q + a]);
            for (int a = 0; a < 4; ++a) add(g.rotations[4 * q + a], w[6 + a], &dr[4 * q + a]);
            add(g.opacity_logits[q], w[10], &dop[q]);
            for (int c = 0; c < C; ++c) add(g.values[C * q + c], w[11 + c], &dv[C * q + c]);
          }
          residual[0] = loss;
          if (!jacobians) return true;
          decoder.Backward({dm.data(), ds.data(), dr.data(), dop.data(), dv.data()}, jacobians);
          if (wrong_block >= 0 && jacobians[wrong_block]) {
            const std::vector<int> sizes = BlockSizes();
            for (int e = 0; e < sizes[wrong_block]; ++e) jacobians[wrong_block][e] *= 1.02;
          }
          return true;
        });
  }
  ceres::NumericDiffOptions Numeric() const {
    ceres::NumericDiffOptions numeric;
    numeric.ridders_relative_initial_step_size = 1e-6;  // not across the ReLU kinks
    return numeric;
  }
};

TEST(NeuralGaussianDecoder, BackwardAgreesWithFiniteDifferencesForEveryBlock) {
  for (unsigned seed : {1u, 2u}) {
    const WeightedAttributes w(seed, true);
    const FunctionCost cost = w.Cost();
    testing::ExpectGradientCheckerAgrees(cost, Stage1Parameters(w.model.store), w.Numeric(), 1e-5,
                                         1e-9);
  }
}

TEST(NeuralGaussianDecoder, BackwardWithoutSegmentationZeroesTheSegmentationBlocks) {
  const WeightedAttributes w(3, false);
  const FunctionCost cost = w.Cost();
  const std::vector<const double*> params = Stage1Parameters(w.model.store);
  testing::ExpectGradientCheckerAgrees(cost, params, w.Numeric(), 1e-5, 1e-9);
  // Backward overwrites: blocks the view does not reach come back zero, not left as they were.
  std::vector<std::vector<double>> gradients;
  std::vector<double*> pointers;
  for (int size : w.BlockSizes())
    gradients.emplace_back(size, std::numeric_limits<double>::quiet_NaN());
  for (auto& g : gradients) pointers.push_back(g.data());
  double loss = 0;
  ASSERT_TRUE(cost.Evaluate(params.data(), &loss, pointers.data()));
  for (int b : {static_cast<int>(kSegmentationBlock), kFirstDecoderBlock + 4 * kInstanceDecoder,
                kFirstDecoderBlock + 4 * kHierarchicalDecoder + 3})
    for (double v : gradients[b]) ASSERT_EQ(v, 0.0) << "block " << b;
  double offsets = 0;
  for (double v : gradients[kOffsetsBlock]) offsets += std::abs(v);
  EXPECT_GT(offsets, 0.0);
}

TEST(NeuralGaussianDecoder, GradientCheckCatchesAWrongOffsetDerivative) {
  WeightedAttributes w(1, true);
  w.wrong_block = kOffsetsBlock;
  const FunctionCost cost = w.Cost();
  const std::vector<std::string> failures = testing::GradientCheckFailures(
      cost, Stage1Parameters(w.model.store), w.Numeric(), 1e-5, 1e-9);
  ASSERT_FALSE(failures.empty());
  for (size_t f = 0; f + 1 < failures.size(); ++f)  // the last one is the count
    EXPECT_NE(failures[f].find("block 1 entry"), std::string::npos) << failures[f];
}

}  // namespace
}  // namespace sg

namespace sg {
namespace {

// Decode and backward of a model with many chunks and gradient blocks, at `threads` threads, with
// fixed random upstream gradients: the Gaussians' attributes, then every block's gradient.
template <typename S>
std::vector<std::vector<double>> DecodeAndBackward(const SmallStage1Model& s, int threads) {
  const tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                                    static_cast<size_t>(threads));
  const std::vector<const double*> params = Stage1Parameters(s.store);
  NeuralGaussianDecoder<S> decoder;
  NeuralGaussians<S> g;
  decoder.Decode(s.sizes, s.anchors(), params.data(), s.camera, true, &g);
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  auto random = [&](size_t size) {
    std::vector<S> v(size);
    for (S& x : v) x = S(n(rng));
    return v;
  };
  const size_t count = size_t(g.count);
  const std::vector<S> means = random(3 * count), log_scales = random(3 * count),
                       rotations = random(4 * count), opacity = random(count),
                       values = random(size_t(g.channels) * count);
  std::vector<std::vector<double>> out = {
      std::vector<double>(g.means.begin(), g.means.end()),
      std::vector<double>(g.log_scales.begin(), g.log_scales.end()),
      std::vector<double>(g.rotations.begin(), g.rotations.end()),
      std::vector<double>(g.opacity_logits.begin(), g.opacity_logits.end()),
      std::vector<double>(g.values.begin(), g.values.end())};
  std::vector<double*> gradients;
  const size_t first = out.size();
  for (const std::string& name : AnchorModel::TensorNames())
    out.emplace_back(size_t(s.store.Get(name).size()), -1.0);
  for (size_t b = first; b < out.size(); ++b) gradients.push_back(out[b].data());
  decoder.Backward(
      {means.data(), log_scales.data(), rotations.data(), opacity.data(), values.data()},
      gradients.data());
  return out;
}

TEST(NeuralGaussianDecoder, ManyChunksAreBitIdenticalWithAnyThreadCount) {
  SmallStage1Model s(4, 3000);
  s.camera.width = 60;  // most anchors in view, some out
  const auto one = DecodeAndBackward<float>(s, 1);
  const auto two = DecodeAndBackward<float>(s, 2);
  ASSERT_EQ(one.size(), two.size());
  for (size_t b = 0; b < one.size(); ++b) EXPECT_EQ(one[b], two[b]) << "array " << b;
}

TEST(NeuralGaussianDecoder, ManyChunksFloatAgreesWithDouble) {
  SmallStage1Model s(5, 3000);
  s.camera.width = 60;
  const auto f = DecodeAndBackward<float>(s, 2);
  const auto d = DecodeAndBackward<double>(s, 2);
  ASSERT_EQ(f.size(), d.size());
  for (size_t b = 0; b < f.size(); ++b) {
    ASSERT_EQ(f[b].size(), d[b].size()) << "array " << b;
    double scale = 1e-3;
    for (double v : d[b]) scale = std::max(scale, std::abs(v));
    for (size_t e = 0; e < f[b].size(); ++e)
      ASSERT_NEAR(f[b][e], d[b][e], 2e-4 * scale) << "array " << b << " entry " << e;
  }
}

}  // namespace
}  // namespace sg
