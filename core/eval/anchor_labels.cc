#include "core/eval/anchor_labels.h"

#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

#include "core/io/image.h"
#include "core/io/npy.h"
#include "core/model/anchor_model.h"
#include "core/model/stage1_renderer.h"
#include "core/raster_camera.h"

namespace sg {

std::vector<int> PointGroundTruth(const Dataset& d, const RowMatrix<float>& points,
                                  const std::string& kind, double tolerance) {
  const int n = static_cast<int>(points.rows());
  std::vector<std::map<int, int>> votes(n);
  bool any = false;
  for (const View& view : d.views) {
    const std::filesystem::path ids_file = d.root / "gt" / (view.name + "_" + kind + ".png");
    const std::filesystem::path depth_file = d.root / "gt" / (view.name + "_depth.npy");
    if (!std::filesystem::exists(ids_file) || !std::filesystem::exists(depth_file)) continue;
    any = true;
    const cv::Mat ids = ReadLabelImage(ids_file) - 1;
    const NpyArray depth_array = ReadNpy(depth_file);
    const std::vector<float> depth = depth_array.ToFloat();
    const int H = ids.rows, W = ids.cols;
    if (depth.size() != size_t(H) * W) continue;
    // Ground truth is at the full image size; the camera may be downscaled.
    const double sx = double(W) / view.camera.width, sy = double(H) / view.camera.height;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d c = view.pose.ToCamera(points.row(i).transpose().cast<double>());
      if (c.z() <= 0) continue;
      const int u =
          static_cast<int>(std::floor((view.camera.fx * c.x() / c.z() + view.camera.cx) * sx));
      const int v =
          static_cast<int>(std::floor((view.camera.fy * c.y() / c.z() + view.camera.cy) * sy));
      if (u < 0 || v < 0 || u >= W || v >= H) continue;
      const float z = depth[size_t(v) * W + u];
      if (z <= 0 || std::abs(z - c.z()) > tolerance * c.z())
        continue;  // occluded, or off the surface
      ++votes[i][ids.at<int>(v, u)];
    }
  }
  if (!any) return {};
  std::vector<int> label(n, -1);
  for (int i = 0; i < n; ++i) {
    int best = 0;
    for (const auto& [id, count] : votes[i])
      if (count > best) best = count, label[i] = id;
  }
  return label;
}

std::vector<int> AnchorGroundTruth(const Dataset& d, const ParameterStore& stage1,
                                   const std::string& kind) {
  const View& view = d.views[d.train.empty() ? 0 : d.train.front()];
  const std::vector<const double*> params = Stage1Parameters(stage1);
  NeuralGaussianDecoder<float> decoder;
  NeuralGaussians<float> g;
  decoder.Decode(AnchorModel::ReadOptions(stage1), AnchorModel::Count(stage1), params.data(),
                 ToRasterCamera(view.camera, view.pose), false, &g);
  RowMatrix<float> means(g.count, 3);
  for (int q = 0; q < g.count; ++q)
    for (int a = 0; a < 3; ++a) means(q, a) = g.means[3 * q + a];
  const std::vector<int> labels = PointGroundTruth(d, means, kind);
  if (labels.empty()) return {};
  std::vector<std::map<int, double>> votes(static_cast<size_t>(AnchorModel::Count(stage1)));
  for (int q = 0; q < g.count; ++q)
    if (labels[q] >= 0) votes[g.anchor[q]][labels[q]] += g.opacity[q];
  std::vector<int> out(votes.size(), -1);
  for (size_t i = 0; i < votes.size(); ++i) {
    double best = 0;
    for (const auto& [id, w] : votes[i])
      if (w > best) best = w, out[i] = id;
  }
  return out;
}

}  // namespace sg
