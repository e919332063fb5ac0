#include "core/model/stage1_renderer.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/io/image.h"
#include "core/model/anchor_model.h"
#include "core/model/superg_set.h"
#include "core/phase_profile.h"

namespace sg {

template <typename S>
void RenderStage1(const AnchorModelOptions& sizes, int num_anchors, const double* const* parameters,
                  const raster::RasterCamera& camera, const float background[3], bool segmentation,
                  Stage1Render<S>* r, const uint8_t* feature_pixels) {
  ScopedPhase decode("decode (anchor selection, MLPs)");
  r->decoder.Decode(sizes, num_anchors, parameters, camera, segmentation, &r->gaussians);
  decode.Stop();
  ScopedPhase forward("rasterize forward");
  r->background.assign(static_cast<size_t>(r->gaussians.channels), S(0));
  for (int c = 0; c < 3; ++c) r->background[c] = S(background[c]);
  raster::BasicRenderOptions<S> options{r->background.data(), false};
  if (segmentation && feature_pixels) {
    options.sampled = feature_pixels;
    options.dense_channels = 3;
  }
  r->rasterizer.Forward(camera, r->gaussians.Inputs(), options, &r->output);
}

template void RenderStage1(const AnchorModelOptions&, int, const double* const*,
                           const raster::RasterCamera&, const float[3], bool, Stage1Render<float>*,
                           const uint8_t*);
template void RenderStage1(const AnchorModelOptions&, int, const double* const*,
                           const raster::RasterCamera&, const float[3], bool, Stage1Render<double>*,
                           const uint8_t*);

std::vector<const double*> Stage1Parameters(const ParameterStore& store) {
  std::vector<const double*> p;
  for (const std::string& name : AnchorModel::TensorNames()) p.push_back(store.Get(name).data);
  return p;
}

Stage1Image RenderStage1Image(const ParameterStore& store, const raster::RasterCamera& camera,
                              const float background[3], bool segmentation) {
  const AnchorModelOptions sizes = AnchorModel::ReadOptions(store);
  const std::vector<const double*> params = Stage1Parameters(store);
  Stage1Render<float> r;
  RenderStage1(sizes, AnchorModel::Count(store), params.data(), camera, background, segmentation,
               &r);
  const int W = camera.width, H = camera.height;
  const size_t plane = size_t(W) * H;
  Stage1Image image;
  image.gaussians = r.gaussians.count;
  image.rgb = ImageFromPlanar(r.output.image.data(), H, W);
  image.alpha = cv::Mat(H, W, CV_32FC1, r.output.alpha.data()).clone();
  if (segmentation) {
    image.instance_dim = sizes.instance_dim;
    image.hierarchical_dim = sizes.hierarchical_dim;
    const float* features = r.output.image.data() + 3 * plane;
    image.instance.assign(features, features + sizes.instance_dim * plane);
    image.hierarchical.assign(features + sizes.instance_dim * plane,
                              features + (sizes.instance_dim + sizes.hierarchical_dim) * plane);
  }
  return image;
}

namespace {

// Decodes the anchors with keep[a] != 0 (every anchor without `keep`) at `camera`; g.anchor then
// indexes `anchors`, the decoded anchors' indices in the store. Only the kept anchors are decoded:
// each anchor's Gaussians depend on its own rows and the shared MLPs alone, and a selected object
// is a small part of the scene, so a text query's mask costs its object's decoding rather than
// the whole scene's.
void DecodeKeptAnchors(const ParameterStore& store, const raster::RasterCamera& camera,
                       const std::vector<uint8_t>* keep, std::vector<int>* anchors,
                       NeuralGaussians<float>* g) {
  const int n = AnchorModel::Count(store);
  anchors->clear();
  for (int a = 0; a < n; ++a)
    if (!keep || (*keep)[a]) anchors->push_back(a);
  std::vector<const double*> params = Stage1Parameters(store);
  const std::vector<std::string> per_anchor = AnchorModel::PerAnchorTensors();
  std::vector<std::vector<double>> gathered(per_anchor.size());
  if (keep)
    for (size_t t = 0; t < per_anchor.size(); ++t) {
      const TensorView v = store.Get(per_anchor[t]);
      gathered[t].resize(anchors->size() * static_cast<size_t>(v.cols));
      for (size_t i = 0; i < anchors->size(); ++i)
        std::copy_n(&v.at((*anchors)[i], 0), v.cols, &gathered[t][i * v.cols]);
      params[t] = gathered[t].data();  // TensorNames() lists the per-anchor tensors first
    }
  NeuralGaussianDecoder<float> decoder;
  decoder.Decode(AnchorModel::ReadOptions(store), static_cast<int>(anchors->size()), params.data(),
                 camera, false, g);
}

}  // namespace

std::vector<float> RenderAnchorValues(const ParameterStore& store,
                                      const raster::RasterCamera& camera,
                                      const RowMatrix<float>& values_of_anchor,
                                      const float* background, const std::vector<uint8_t>* keep,
                                      std::vector<float>* alpha) {
  const int n = AnchorModel::Count(store), C = static_cast<int>(values_of_anchor.cols());
  if (values_of_anchor.rows() != n || C == 0 || (keep && static_cast<int>(keep->size()) != n))
    throw Error("RenderAnchorValues", "one row of values (and keep flag) per anchor expected");
  std::vector<int> anchors;
  NeuralGaussians<float> g;
  DecodeKeptAnchors(store, camera, keep, &anchors, &g);
  // Every decoded Gaussian is kept; it carries its anchor's values.
  g.channels = C;
  g.values.resize(static_cast<size_t>(g.count) * C);
  for (int q = 0; q < g.count; ++q)
    std::copy_n(values_of_anchor.row(anchors[g.anchor[q]]).data(), C, &g.values[size_t(q) * C]);
  raster::Rasterizer rasterizer;
  raster::RenderOutput out;
  rasterizer.Forward(camera, g.Inputs(), {background, false}, &out);
  if (alpha) *alpha = std::move(out.alpha);
  return std::move(out.image);
}

cv::Mat RenderAnchorColours(const ParameterStore& store, const raster::RasterCamera& camera,
                            const std::vector<cv::Vec3f>& colour_of_anchor,
                            const float background[3], const std::vector<uint8_t>* keep,
                            cv::Mat* alpha) {
  RowMatrix<float> colours(colour_of_anchor.size(), 3);
  for (size_t a = 0; a < colour_of_anchor.size(); ++a)
    for (int c = 0; c < 3; ++c) colours(a, c) = colour_of_anchor[a][c];
  std::vector<float> a;
  const std::vector<float> image =
      RenderAnchorValues(store, camera, colours, background, keep, alpha ? &a : nullptr);
  if (alpha) {
    alpha->create(camera.height, camera.width, CV_32FC1);
    std::copy(a.begin(), a.end(), alpha->ptr<float>());
  }
  return ImageFromPlanar(image.data(), camera.height, camera.width);
}

GaussianCloud NeuralGaussianCloud(const ParameterStore& store, const raster::RasterCamera& camera,
                                  const std::vector<cv::Vec3f>& colour_of_anchor,
                                  const std::vector<std::string>& label_names,
                                  const std::vector<std::vector<int>>& labels_of_anchor,
                                  const std::vector<uint8_t>* keep) {
  const int n = AnchorModel::Count(store);
  if ((!colour_of_anchor.empty() && static_cast<int>(colour_of_anchor.size()) != n) ||
      labels_of_anchor.size() != label_names.size() ||
      (keep && static_cast<int>(keep->size()) != n))
    throw Error("NeuralGaussianCloud",
                "one colour (or none) and keep flag per anchor and one label list per name "
                "expected");
  std::vector<int> anchors;
  NeuralGaussians<float> g;
  DecodeKeptAnchors(store, camera, keep, &anchors, &g);
  GaussianCloud cloud;
  cloud.positions.assign(g.means.begin(), g.means.end());
  cloud.normals.assign(g.means.size(), 0.0f);
  cloud.log_scales.assign(g.log_scales.begin(), g.log_scales.end());
  cloud.opacity_logits.assign(g.opacity_logits.begin(), g.opacity_logits.end());
  cloud.extra_names = label_names;
  for (int q = 0; q < g.count; ++q) {
    const int a = anchors[g.anchor[q]];
    const float* r = &g.rotations[4 * q];
    const float norm =
        std::max(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]), 1e-12f);
    for (int k = 0; k < 4; ++k) cloud.rotations.push_back(r[k] / norm);
    for (int c = 0; c < 3; ++c)
      cloud.sh_dc.push_back(RgbToShDc(colour_of_anchor.empty()
                                          ? g.values[static_cast<size_t>(q) * g.channels + c]
                                          : colour_of_anchor[a][c]));
    for (const std::vector<int>& labels : labels_of_anchor)
      cloud.extra.push_back(static_cast<float>(labels[a]));
  }
  return cloud;
}

AnchorSegmentation LiftAnchorSegmentation(const ParameterStore& store,
                                          const std::vector<raster::RasterCamera>& cameras,
                                          float interior_cosine) {
  const AnchorModelOptions sizes = AnchorModel::ReadOptions(store);
  const int n = AnchorModel::Count(store), Di = sizes.instance_dim, Dh = sizes.hierarchical_dim;
  const std::vector<const double*> params = Stage1Parameters(store);
  RowMatrix<double> instance = RowMatrix<double>::Zero(n, Di),
                    hierarchical = RowMatrix<double>::Zero(n, Dh);
  const float black[3] = {0, 0, 0};
  for (const raster::RasterCamera& camera : cameras) {
    Stage1Render<float> r;
    RenderStage1(sizes, n, params.data(), camera, black, true, &r);
    const size_t plane = size_t(camera.width) * camera.height;
    std::vector<float> upstream(r.output.image.size(), 0.0f);
    const int W = camera.width, H = camera.height;
    for (const auto& [first, dim] : {std::pair{3, Di}, std::pair{3 + Di, Dh}}) {
      std::vector<float> unit(size_t(dim) * plane);
      for (size_t p = 0; p < plane; ++p) {
        double n2 = 0;
        for (int c = 0; c < dim; ++c)
          n2 += double(r.output.image[(first + c) * plane + p]) *
                r.output.image[(first + c) * plane + p];
        const float inv = static_cast<float>(1.0 / std::sqrt(n2 + 1e-12));
        for (int c = 0; c < dim; ++c)
          unit[c * plane + p] = r.output.image[(first + c) * plane + p] * inv;
      }
      // Only pixels inside a region of one feature lift: where a pixel's feature leaves its
      // neighbours' (cosine <= interior_cosine), it is a blend across a boundary.
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          const size_t p = size_t(y) * W + x;
          bool interior = true;
          for (int dy = -1; dy <= 1 && interior; ++dy)
            for (int dx = -1; dx <= 1 && interior; ++dx) {
              const int yy = std::clamp(y + dy, 0, H - 1), xx = std::clamp(x + dx, 0, W - 1);
              float dot = 0;
              for (int c = 0; c < dim; ++c)
                dot += unit[c * plane + p] * unit[c * plane + size_t(yy) * W + xx];
              interior = dot > interior_cosine;
            }
          if (interior)
            for (int c = 0; c < dim; ++c) upstream[(first + c) * plane + p] = unit[c * plane + p];
        }
    }
    raster::GaussianGradients g;
    r.rasterizer.Backward(upstream.data(), nullptr, nullptr, &g);
    const int C = r.gaussians.channels;
    for (int q = 0; q < r.gaussians.count; ++q) {
      const int a = r.gaussians.anchor[q];
      for (int c = 0; c < Di; ++c) instance(a, c) += g.values[size_t(q) * C + 3 + c];
      for (int c = 0; c < Dh; ++c) hierarchical(a, c) += g.values[size_t(q) * C + 3 + Di + c];
    }
  }
  AnchorSegmentation out = DecodeAnchorSegmentation(store);
  for (int i = 0; i < n; ++i) {
    if (instance.row(i).norm() > 1e-9)
      out.instance.row(i) = instance.row(i).normalized().cast<float>();
    if (hierarchical.row(i).norm() > 1e-9)
      out.hierarchical.row(i) = hierarchical.row(i).normalized().cast<float>();
  }
  return out;
}

}  // namespace sg
