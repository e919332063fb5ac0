#include "core/camera.h"

#include <cmath>

namespace sg {

double Camera::FovX() const { return 2.0 * std::atan(0.5 * width / fx); }
double Camera::FovY() const { return 2.0 * std::atan(0.5 * height / fy); }

Camera Camera::Resized(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  return Camera{new_width, new_height, fx * sx, fy * sy, cx * sx, cy * sy};
}

Pose Pose::FromQuaternion(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Pose pose;
  pose.R = q.normalized().toRotationMatrix();
  pose.t = t;
  return pose;
}

Pose Pose::LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                  const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();  // forward
  Eigen::Vector3d x = z.cross(up);                        // right (y is down)
  if (x.norm() < 1e-9) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Pose pose;
  pose.R.row(0) = x.transpose();
  pose.R.row(1) = y.transpose();
  pose.R.row(2) = z.transpose();
  pose.t = -pose.R * eye;
  return pose;
}

}  // namespace sg
