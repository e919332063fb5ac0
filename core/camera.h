// Pinhole camera and world-to-camera pose in the conventions of COLMAP and the 3DGS rasterizer:
// OpenCV axes (x right, y down, z forward), pixel (i, j) centred at (i + 0.5, j + 0.5).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace sg {

struct Camera {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;

  double FovX() const;
  double FovY() const;
  // Same camera at a different resolution (intrinsics scaled with the image).
  Camera Resized(int new_width, int new_height) const;
};

// x_cam = R * x_world + t.
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d Center() const { return -R.transpose() * t; }
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& x_world) const { return R * x_world + t; }
  Eigen::Quaterniond Rotation() const { return Eigen::Quaterniond(R); }
  static Pose FromQuaternion(const Eigen::Quaterniond& q, const Eigen::Vector3d& t);
  // A camera at `eye` looking at `target`; `up` is the world's up direction.
  static Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                     const Eigen::Vector3d& up);
};

// Pixel coordinates (continuous, pixel centres at +0.5) of a camera-space point with z > 0.
inline Eigen::Vector2d ProjectToPixel(const Camera& camera, const Eigen::Vector3d& x_cam) {
  return {camera.fx * x_cam.x() / x_cam.z() + camera.cx,
          camera.fy * x_cam.y() / x_cam.z() + camera.cy};
}

}  // namespace sg
