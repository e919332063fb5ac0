#include "core/raster_camera.h"

namespace sg {

raster::RasterCamera ToRasterCamera(const Camera& camera, const Pose& pose) {
  raster::RasterCamera c;
  c.width = camera.width;
  c.height = camera.height;
  c.fx = static_cast<float>(camera.fx);
  c.fy = static_cast<float>(camera.fy);
  c.cx = static_cast<float>(camera.cx);
  c.cy = static_cast<float>(camera.cy);
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) c.R[3 * r + k] = static_cast<float>(pose.R(r, k));
    c.t[r] = static_cast<float>(pose.t[r]);
  }
  return c;
}

}  // namespace sg
