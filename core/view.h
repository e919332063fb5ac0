// One posed image of a scene, whatever format it came from.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

#include "core/camera.h"

namespace sg {

struct View {
  std::string name;                  // image stem, e.g. "frame_00041" or "r_0"
  std::filesystem::path image_path;  // absolute or relative to the working directory
  Camera camera;
  Pose pose;      // world to camera, OpenCV axes
  cv::Mat rgb;    // CV_32FC3 RGB in [0, 1]; empty when images were not loaded
  cv::Mat alpha;  // CV_32FC1, only for RGBA sources

  // The name as one file name (a name may hold folders, e.g. "images/r_0"): '/' becomes '_'.
  std::string FileStem() const;
  // Shrinks the image (area filter) and the camera by an integer factor, as 3DGS's -r option does.
  void Downscale(int factor);
};

}  // namespace sg
