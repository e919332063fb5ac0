#include "core/spatial/point_index.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <nanoflann.hpp>
#include <numeric>

namespace sg {

// nanoflann's dataset adaptor over the point vector.
struct PointIndex::Tree {
  struct Adaptor {
    const std::vector<Eigen::Vector3f>* points;
    size_t kdtree_get_point_count() const { return points->size(); }
    float kdtree_get_pt(size_t i, size_t dim) const { return (*points)[i][static_cast<int>(dim)]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor>,
                                                    Adaptor, 3, size_t>;
  Adaptor adaptor;
  Index index;
  explicit Tree(const std::vector<Eigen::Vector3f>* points)
      : adaptor{points}, index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    index.buildIndex();
  }
};

PointIndex::PointIndex(std::vector<Eigen::Vector3f> points) : points_(std::move(points)) {
  if (!points_.empty()) tree_ = std::make_unique<Tree>(&points_);
}

PointIndex::~PointIndex() = default;

void PointIndex::KNearest(const Eigen::Vector3f& query, int k, std::vector<int>* indices,
                          std::vector<float>* squared_distances) const {
  const size_t n = std::min<size_t>(static_cast<size_t>(std::max(k, 0)), points_.size());
  std::vector<size_t> found(n);
  std::vector<float> d2(n);
  const size_t got = n == 0 ? 0 : tree_->index.knnSearch(query.data(), n, found.data(), d2.data());
  // Equal distances come back in tree order: sort by (distance, index) so results are canonical.
  std::vector<size_t> order(got);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return d2[a] != d2[b] ? d2[a] < d2[b] : found[a] < found[b];
  });
  indices->resize(got);
  squared_distances->resize(got);
  for (size_t i = 0; i < got; ++i) {
    (*indices)[i] = static_cast<int>(found[order[i]]);
    (*squared_distances)[i] = d2[order[i]];
  }
}

std::vector<double> MeanSquaredNeighbourDistance(const std::vector<Eigen::Vector3f>& points,
                                                 int k) {
  std::vector<double> out(points.size(), 1e-7);
  if (points.size() < 2) return out;
  const PointIndex index(points);
  tbb::parallel_for(size_t{0}, points.size(), [&](size_t i) {
    std::vector<int> ids;
    std::vector<float> d2;
    index.KNearest(points[i], k + 1, &ids, &d2);
    double sum = 0;
    int used = 0;
    for (size_t j = 0; j < ids.size() && used < k; ++j)
      if (ids[j] != static_cast<int>(i)) sum += d2[j], ++used;
    out[i] = std::max(1e-7, used ? sum / used : 0.0);
  });
  return out;
}

double MedianNearestNeighbourDistance(const std::vector<Eigen::Vector3f>& points) {
  if (points.size() < 2) return 0.0;
  const PointIndex index(points);
  std::vector<double> nearest(points.size());
  tbb::parallel_for(size_t{0}, points.size(), [&](size_t i) {
    std::vector<int> ids;
    std::vector<float> d2;
    index.KNearest(points[i], 2, &ids, &d2);
    nearest[i] = ids[0] == static_cast<int>(i) ? d2[1] : d2[0];  // duplicates may come first
  });
  std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2, nearest.end());
  return std::sqrt(nearest[nearest.size() / 2]);
}

}  // namespace sg
