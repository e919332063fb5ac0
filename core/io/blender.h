// NeRF/Blender `transforms_<split>.json`: camera_angle_x (or fl_x/fl_y, cx/cy, w/h), per-frame
// camera-to-world matrices in OpenGL axes, converted here to world-to-camera in OpenCV axes.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "core/view.h"

namespace sg {

struct BlenderOptions {
  Eigen::Vector3f background{1, 1, 1};  // RGBA images are composited onto this colour
  bool load_images = true;              // false: only read the image size from the first image
};

// Frames of one transforms file; image paths are resolved relative to the file's folder, with
// ".png" appended when the stored path has no extension.
std::vector<View> ReadBlenderTransforms(const std::filesystem::path& json_path,
                                        const BlenderOptions& options = {});

}  // namespace sg
