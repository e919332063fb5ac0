// A dataset view's camera and pose as the rasterizer's camera (float, OpenCV axes).
#pragma once

#include "core/camera.h"
#include "rasterizer/rasterizer.h"

namespace sg {

raster::RasterCamera ToRasterCamera(const Camera& camera, const Pose& pose);

}  // namespace sg
