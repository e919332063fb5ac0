#include "core/model/stage1_renderer.h"

#include "core/model/anchor_model.h"

namespace sg {

template <typename S>
void RenderStage1(const AnchorModelOptions& sizes, int num_anchors, const double* const* parameters,
                  const raster::RasterCamera& camera, const float background[3], bool segmentation,
                  Stage1Render<S>* r) {
  r->decoder.Decode(sizes, num_anchors, parameters, camera, segmentation, &r->gaussians);
  r->background.assign(static_cast<size_t>(r->gaussians.channels), S(0));
  for (int c = 0; c < 3; ++c) r->background[c] = S(background[c]);
  r->rasterizer.Forward(camera, r->gaussians.Inputs(), {r->background.data(), false}, &r->output);
}

template void RenderStage1(const AnchorModelOptions&, int, const double* const*, const raster::RasterCamera&,
                           const float[3], bool, Stage1Render<float>*);
template void RenderStage1(const AnchorModelOptions&, int, const double* const*, const raster::RasterCamera&,
                           const float[3], bool, Stage1Render<double>*);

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
  RenderStage1(sizes, AnchorModel::Count(store), params.data(), camera, background, segmentation, &r);
  const int W = camera.width, H = camera.height;
  const size_t plane = size_t(W) * H;
  Stage1Image image;
  image.gaussians = r.gaussians.count;
  image.rgb.create(H, W, CV_32FC3);
  image.alpha.create(H, W, CV_32FC1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t p = size_t(y) * W + x;
      for (int c = 0; c < 3; ++c) image.rgb.at<cv::Vec3f>(y, x)[c] = r.output.image[c * plane + p];
      image.alpha.at<float>(y, x) = r.output.alpha[p];
    }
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

}  // namespace sg
