// Synthetic anchors for the clustering tests: well separated blobs of points, each with its own
// geometry and segmentation features (plus small noise), and the blob of every anchor.
#pragma once

#include <random>
#include <vector>

#include "clustering/clustering_method.h"

namespace sg::testing {

struct Blobs {
  AnchorFeatures anchors;
  std::vector<int> blob_of_anchor;
};

// Blob b is centred on a corner of the unit cube (b < 8) with positions spread by `spread`.
inline Blobs MakeBlobs(int blobs, int per_blob, int geometry_dim, int segmentation_dim,
                       float spread, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0, 1);
  auto random_rows = [&](int rows, int cols, float scale) {
    RowMatrixXf m(rows, cols);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * normal(rng);
    return m;
  };
  const RowMatrixXf geometry_of_blob = random_rows(blobs, geometry_dim, 1);
  const RowMatrixXf segmentation_of_blob = random_rows(blobs, segmentation_dim, 1);
  const int n = blobs * per_blob;
  Blobs out;
  out.anchors.positions = random_rows(n, 3, spread);
  out.anchors.geometry = random_rows(n, geometry_dim, 0.05f);
  out.anchors.segmentation = random_rows(n, segmentation_dim, 0.05f);
  for (int i = 0; i < n; ++i) {
    const int b = i % blobs;
    for (int axis = 0; axis < 3; ++axis) out.anchors.positions(i, axis) += float(b >> axis & 1);
    out.anchors.geometry.row(i) += geometry_of_blob.row(b);
    out.anchors.segmentation.row(i) += segmentation_of_blob.row(b);
    out.blob_of_anchor.push_back(b);
  }
  return out;
}

// Uniform positions in the unit cube and standard normal features: no structure to find.
inline AnchorFeatures RandomAnchors(int n, int geometry_dim, int segmentation_dim,
                                    unsigned seed = 2) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0, 1);
  std::normal_distribution<float> normal(0, 1);
  AnchorFeatures a;
  a.positions.resize(n, 3);
  a.geometry.resize(n, geometry_dim);
  a.segmentation.resize(n, segmentation_dim);
  for (Eigen::Index i = 0; i < a.positions.size(); ++i) a.positions.data()[i] = uniform(rng);
  for (Eigen::Index i = 0; i < a.geometry.size(); ++i) a.geometry.data()[i] = normal(rng);
  for (Eigen::Index i = 0; i < a.segmentation.size(); ++i) a.segmentation.data()[i] = normal(rng);
  return a;
}

}  // namespace sg::testing
