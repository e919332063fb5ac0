#include "experiments/pipeline/vertex_labels.h"

#include <cmath>

#include "core/error.h"
#include "core/io/scannet.h"
#include "core/model/anchor_model.h"
#include "core/spatial/point_index.h"

namespace sg {

std::vector<std::string> ClassSubset::Names() const {
  std::vector<std::string> names;
  for (int id : nyu40) {
    const int c = ScanNetClassOfNyu40(id);
    if (c < 0)
      throw Error("class subset " + name,
                  "NYU40 id " + std::to_string(id) + " is not a ScanNet class");
    names.push_back(ScanNetClassNames()[c]);
  }
  return names;
}

const std::vector<ClassSubset>& OpenGaussianSubsets() {
  static const std::vector<ClassSubset> subsets = {
      {"19 classes", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 24, 28, 33, 34, 36}},
      {"15 classes", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 14, 16, 33, 34}},
      {"10 classes", {1, 2, 4, 5, 6, 7, 8, 9, 10, 33}}};
  return subsets;
}

std::vector<Eigen::Vector3f> NeuralGaussianPositions(const ParameterStore& stage1) {
  const TensorView x = stage1.Get(AnchorModel::kPosition),
                   offsets = stage1.Get(AnchorModel::kOffsets),
                   scaling = stage1.Get(AnchorModel::kScaling);
  const int k = offsets.cols / 3;
  std::vector<Eigen::Vector3f> positions;
  positions.reserve(static_cast<size_t>(x.rows) * k);
  for (int i = 0; i < x.rows; ++i)
    for (int j = 0; j < k; ++j) {
      Eigen::Vector3f p;
      for (int a = 0; a < 3; ++a)
        p[a] =
            static_cast<float>(x.at(i, a) + offsets.at(i, 3 * j + a) * std::exp(scaling.at(i, a)));
      positions.push_back(p);
    }
  return positions;
}

std::vector<int> NearestPoints(const std::vector<Eigen::Vector3f>& queries,
                               const std::vector<Eigen::Vector3f>& points) {
  if (points.empty()) throw Error("NearestPoints", "no points to search");
  const PointIndex index(points);
  std::vector<int> nearest(queries.size());
  std::vector<int> found;
  std::vector<float> distances;
  for (size_t q = 0; q < queries.size(); ++q) {
    index.KNearest(queries[q], 1, &found, &distances);
    nearest[q] = found[0];
  }
  return nearest;
}

std::vector<int> BestClass(const RowMatrix<float>& features, const RowMatrix<float>& classes) {
  const RowMatrix<float> cosines = features * classes.transpose();
  std::vector<int> best(static_cast<size_t>(features.rows()));
  for (Eigen::Index r = 0; r < cosines.rows(); ++r) {
    Eigen::Index c = 0;
    cosines.row(r).maxCoeff(&c);
    best[static_cast<size_t>(r)] = static_cast<int>(c);
  }
  return best;
}

SubsetScore ScoreVertices(const std::vector<int>& vertex_nyu40, const std::vector<int>& predicted,
                          const ClassSubset& subset) {
  if (vertex_nyu40.size() != predicted.size())
    throw Error("ScoreVertices", "one prediction per vertex expected");
  const int C = static_cast<int>(subset.nyu40.size());
  ClassTally tally(C);
  SubsetScore s;
  s.name = subset.name;
  for (size_t v = 0; v < vertex_nyu40.size(); ++v) {
    int truth = -1;
    for (int c = 0; c < C; ++c)
      if (subset.nyu40[c] == vertex_nyu40[v]) truth = c;
    s.vertices += truth >= 0;
    tally.Add(truth, predicted[v]);
  }
  s.classes = tally.Scores(subset.Names());
  MeanScores(s.classes, &s.miou, &s.macc);
  return s;
}

}  // namespace sg
