// Textured solid primitives of the synthetic scene, intersected exactly by rays.
#pragma once

#include <Eigen/Core>

namespace sg::synthetic {

enum class Shape { kEllipsoid, kBox, kCylinder };
// kWoodGrain: growth rings around the local x axis, bent by noise, with fine fibres.
// kCloth: a woven plaid (bands of two colours, threads crossing over and under).
// kPrintedLabel: rows of glyph-like ink marks, as on a printed label; on a cylinder the rows run
// around its axis.
enum class Pattern { kNoise, kChecker, kStripes, kWoodGrain, kCloth, kPrintedLabel };

struct Primitive {
  Shape shape = Shape::kEllipsoid;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // local to world
  // Ellipsoid: radii. Box: half extents. Cylinder: (radius, radius, half height), axis = local z.
  Eigen::Vector3d half = Eigen::Vector3d::Ones();
  Eigen::Vector3f color_a{0.5f, 0.5f, 0.5f};
  Eigen::Vector3f color_b{0.5f, 0.5f, 0.5f};
  Pattern pattern = Pattern::kNoise;
  double pattern_frequency = 10.0;  // pattern cells per scene unit
  // Relative brightness amplitude of a fine noise octave (7.3x the pattern frequency) over the
  // pattern: the texture detail of a real capture, which Scaffold-GS must grow anchors to fit.
  double fine_detail = 0.0;
  int object = -1;  // index of the scene object
  int part = -1;    // global part index

  // Nearest hit in front of the ray origin (t > 0); `normal` is the world-space outward normal.
  bool Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double* t,
                 Eigen::Vector3d* normal) const;
  // Surface colour at a world point (the pattern lives in local coordinates, so it is fixed to
  // the object and consistent across views).
  Eigen::Vector3f Albedo(const Eigen::Vector3d& world_point) const;
  double BoundingRadius() const { return half.maxCoeff() * 1.7320508075688772; }
};

}  // namespace sg::synthetic
