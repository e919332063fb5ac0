#include "core/synthetic/ray_caster.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>

namespace sg::synthetic {
namespace {

const Eigen::Vector3f kSky(0.72f, 0.82f, 0.95f);

struct Hit {
  int primitive = -1;
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d normal;
};

Hit Cast(const SceneLayout& layout, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
         std::vector<uint8_t>* objects_met) {
  Hit best;
  double t;
  Eigen::Vector3d n;
  for (size_t i = 0; i < layout.primitives.size(); ++i) {
    const Primitive& p = layout.primitives[i];
    if (!p.Intersect(o, d, &t, &n)) continue;
    if (objects_met) (*objects_met)[p.object] = 1;
    if (t < best.t) best = {static_cast<int>(i), t, n};
  }
  return best;
}

}  // namespace

Eigen::Vector3f Shade(const SceneLayout& layout, const Primitive& primitive,
                      const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  const double lambert = std::max(0.0, normal.dot(layout.light_direction));
  return primitive.Albedo(point) * static_cast<float>(0.4 + 0.6 * lambert);
}

RenderedView RenderView(const SceneLayout& layout, const CameraView& view, int supersampling) {
  const Camera& cam = view.camera;
  const int W = cam.width, H = cam.height, ss = std::max(1, supersampling);
  const int num_objects = static_cast<int>(layout.objects.size());
  RenderedView out;
  out.rgb.create(H, W, CV_32FC3);
  out.depth = cv::Mat::zeros(H, W, CV_32F);
  out.object_ids = cv::Mat(H, W, CV_32S, cv::Scalar(-1));
  out.part_ids = cv::Mat(H, W, CV_32S, cv::Scalar(-1));
  out.points = cv::Mat::zeros(H, W, CV_32FC3);
  out.amodal.resize(num_objects);
  for (cv::Mat& m : out.amodal) m = cv::Mat::zeros(H, W, CV_8U);

  const Eigen::Matrix3d Rt = view.pose.R.transpose();
  const Eigen::Vector3d origin = view.pose.Center();
  auto ray = [&](double px, double py) {
    return (Rt * Eigen::Vector3d((px - cam.cx) / cam.fx, (py - cam.cy) / cam.fy, 1)).normalized();
  };

  tbb::parallel_for(0, H, [&](int y) {
    std::vector<uint8_t> met(num_objects);
    for (int x = 0; x < W; ++x) {
      // Centre ray: labels, depth, amodal membership.
      std::fill(met.begin(), met.end(), 0);
      const Eigen::Vector3d dc = ray(x + 0.5, y + 0.5);
      const Hit centre = Cast(layout, origin, dc, &met);
      for (int o = 0; o < num_objects; ++o) out.amodal[o].at<uint8_t>(y, x) = met[o];
      if (centre.primitive >= 0) {
        const Primitive& p = layout.primitives[centre.primitive];
        const Eigen::Vector3d hit = origin + centre.t * dc;
        out.object_ids.at<int>(y, x) = p.object;
        out.part_ids.at<int>(y, x) = p.part;
        out.depth.at<float>(y, x) = static_cast<float>(view.pose.ToCamera(hit).z());
        out.points.at<cv::Vec3f>(y, x) = cv::Vec3f(
            static_cast<float>(hit.x()), static_cast<float>(hit.y()), static_cast<float>(hit.z()));
      }
      // Supersampled colour: a box filter over ss x ss sub-pixel rays.
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      for (int sy = 0; sy < ss; ++sy)
        for (int sx = 0; sx < ss; ++sx) {
          const Eigen::Vector3d d = ray(x + (sx + 0.5) / ss, y + (sy + 0.5) / ss);
          const Hit h = Cast(layout, origin, d, nullptr);
          if (h.primitive < 0) {
            sum += kSky;
          } else {
            sum += Shade(layout, layout.primitives[h.primitive], origin + h.t * d, h.normal);
          }
        }
      sum /= static_cast<float>(ss * ss);
      out.rgb.at<cv::Vec3f>(y, x) = cv::Vec3f(sum.x(), sum.y(), sum.z());
    }
  });
  return out;
}

}  // namespace sg::synthetic
