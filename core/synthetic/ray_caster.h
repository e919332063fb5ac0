// Exact ray casting of the synthetic scene: supersampled RGB, and per pixel centre the depth, the
// visible object and part, the 3D hit point, and every object the ray passes through (amodal).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/synthetic/scene_layout.h"

namespace sg::synthetic {

struct RenderedView {
  cv::Mat rgb;                  // CV_32FC3 RGB in [0, 1], supersampled
  cv::Mat depth;                // CV_32F camera-space z of the centre ray, 0 where nothing is hit
  cv::Mat object_ids;           // CV_32S visible object at the pixel centre, -1 for none
  cv::Mat part_ids;             // CV_32S visible global part, -1 for none
  cv::Mat points;               // CV_32FC3 world hit point of the centre ray
  std::vector<cv::Mat> amodal;  // per object, CV_8U: the centre ray meets the object at all
};

RenderedView RenderView(const SceneLayout& layout, const CameraView& view, int supersampling);

// Lambertian shading with an ambient term: view-independent, like the colours a 3DGS fits.
Eigen::Vector3f Shade(const SceneLayout& layout, const Primitive& primitive,
                      const Eigen::Vector3d& point, const Eigen::Vector3d& normal);

}  // namespace sg::synthetic
