#include "core/model/superg_weights.h"

#include <tbb/parallel_for.h>

#include <algorithm>

#include "core/error.h"
#include "core/model/anchor_model.h"
#include "core/model/stage1_renderer.h"

namespace sg {

int SuperGWeights::Strongest(int r) const {
  int best = -1;
  float most = 0;
  for (uint32_t e = offsets[r]; e < offsets[r + 1]; ++e)
    if (weight[e] > most) best = superg[e], most = weight[e];
  return best;
}

size_t SuperGWeights::bytes() const {
  return pixels.size() * sizeof(int32_t) + offsets.size() * sizeof(uint32_t) +
         superg.size() * sizeof(int32_t) + weight.size() * sizeof(float);
}

template <typename S>
RowMatrix<S> SuperGWeights::Apply(const RowMatrix<S>& values) const {
  if (values.rows() != num_superg)
    throw Error("SuperGWeights::Apply", "one row of values per SuperG expected");
  RowMatrix<S> out = RowMatrix<S>::Zero(rows(), values.cols());
  tbb::parallel_for(0, rows(), [&](int r) {
    for (uint32_t k = offsets[r]; k < offsets[r + 1]; ++k)
      out.row(r) += S(weight[k]) * values.row(superg[k]);
  });
  return out;
}
template RowMatrix<float> SuperGWeights::Apply(const RowMatrix<float>&) const;
template RowMatrix<double> SuperGWeights::Apply(const RowMatrix<double>&) const;

SuperGWeights RenderSuperGWeights(const ParameterStore& stage1,
                                  const AnchorAssociation& association, int num_superg,
                                  const raster::RasterCamera& camera, const cv::Mat& pixel_mask) {
  const int n = AnchorModel::Count(stage1), W = camera.width, H = camera.height;
  if (association.anchors() != n || association.weight.size() != association.superg.size())
    throw Error("RenderSuperGWeights", "one row of associated SuperGs per anchor expected");
  const int k = association.k;
  if (!pixel_mask.empty() &&
      (pixel_mask.type() != CV_8U || pixel_mask.rows != H || pixel_mask.cols != W))
    throw Error("RenderSuperGWeights", "the pixel mask must be CV_8U at the camera's size");
  const std::vector<const double*> params = Stage1Parameters(stage1);
  NeuralGaussianDecoder<float> decoder;
  NeuralGaussians<float> g;
  decoder.Decode(AnchorModel::ReadOptions(stage1), n, params.data(), camera, false, &g);
  // Only the blend weights matter: one zero channel.
  raster::GaussianInputs inputs = g.Inputs();
  std::vector<float> zero(static_cast<size_t>(g.count), 0.0f);
  inputs.channels = 1;
  inputs.values = zero.data();
  raster::Rasterizer rasterizer;
  raster::RenderOutput rendered;
  rasterizer.Forward(camera, inputs, {}, &rendered);
  raster::PixelContributions pc;
  rasterizer.Contributions(&pc);

  // Per image row, the pixels' entries mapped to SuperGs and merged; then concatenated in order.
  struct Row {
    std::vector<int32_t> pixels, superg;
    std::vector<uint32_t> counts;
    std::vector<float> weight;
  };
  std::vector<Row> rows(H);
  tbb::parallel_for(0, H, [&](int y) {
    Row& row = rows[y];
    std::vector<std::pair<int32_t, float>> entries;
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * W + x;
      if (pc.offsets[p] == pc.offsets[p + 1] ||
          (!pixel_mask.empty() && pixel_mask.ptr<uint8_t>(y)[x] == 0))
        continue;
      entries.clear();
      for (uint64_t e = pc.offsets[p]; e < pc.offsets[p + 1]; ++e) {
        const size_t a = static_cast<size_t>(g.anchor[pc.gaussian[e]]) * k;
        for (int c = 0; c < k; ++c)
          if (association.superg[a + c] >= 0)
            entries.emplace_back(association.superg[a + c],
                                 pc.weight[e] * association.weight[a + c]);
      }
      std::sort(entries.begin(), entries.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      row.pixels.push_back(static_cast<int32_t>(p));
      uint32_t count = 0;
      for (size_t e = 0; e < entries.size(); ++e) {
        if (e > 0 && entries[e].first == entries[e - 1].first) {
          row.weight.back() += entries[e].second;
          continue;
        }
        row.superg.push_back(entries[e].first);
        row.weight.push_back(entries[e].second);
        ++count;
      }
      row.counts.push_back(count);
    }
  });
  SuperGWeights w;
  w.width = W;
  w.height = H;
  w.num_superg = num_superg;
  for (const Row& row : rows) {
    w.pixels.insert(w.pixels.end(), row.pixels.begin(), row.pixels.end());
    for (uint32_t c : row.counts) w.offsets.push_back(w.offsets.back() + c);
    w.superg.insert(w.superg.end(), row.superg.begin(), row.superg.end());
    w.weight.insert(w.weight.end(), row.weight.begin(), row.weight.end());
  }
  for (int32_t j : w.superg)
    if (j < 0 || j >= num_superg) throw Error("RenderSuperGWeights", "SuperG id out of range");
  return w;
}

}  // namespace sg
