// k-nearest-neighbour queries over a fixed set of 3D points (a nanoflann k-d tree), for anchor
// initialisation and growing (stage 1) and the anchor-SuperG neighbourhoods (stage 2).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace sg {

class PointIndex {
 public:
  explicit PointIndex(std::vector<Eigen::Vector3f> points);
  ~PointIndex();
  PointIndex(const PointIndex&) = delete;
  PointIndex& operator=(const PointIndex&) = delete;

  int size() const { return static_cast<int>(points_.size()); }
  const std::vector<Eigen::Vector3f>& points() const { return points_; }

  // The min(k, size) points nearest to `query`, closest first (ties by index), with squared
  // distances.
  void KNearest(const Eigen::Vector3f& query, int k, std::vector<int>* indices,
                std::vector<float>* squared_distances) const;

 private:
  struct Tree;
  std::vector<Eigen::Vector3f> points_;
  std::unique_ptr<Tree> tree_;
};

// Per point: the mean squared distance to its `k` nearest other points (3DGS / Scaffold-GS
// distCUDA2 with k = 3), floored at 1e-7 as they do. A lone point gets the floor.
std::vector<double> MeanSquaredNeighbourDistance(const std::vector<Eigen::Vector3f>& points,
                                                 int k = 3);

// The median distance from each point to its nearest other point; 0 for fewer than two points.
double MedianNearestNeighbourDistance(const std::vector<Eigen::Vector3f>& points);

}  // namespace sg
