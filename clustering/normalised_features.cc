#include "clustering/normalised_features.h"

#include <cmath>
#include <vector>

namespace sg {

RowMatrixXf NormaliseBlock(const RowMatrixXf& block) {
  if (block.size() == 0) return block;
  const Eigen::RowVectorXd mean = block.cast<double>().colwise().mean();
  RowMatrixXf centred = block.rowwise() - mean.cast<float>();
  const double rms =
      std::sqrt(centred.cast<double>().squaredNorm() / static_cast<double>(block.rows()));
  if (rms > 0) centred /= static_cast<float>(rms);
  return centred;
}

RowMatrixXf NormalisedFeatures(const AnchorFeatures& anchors, bool with_positions) {
  std::vector<const RowMatrixXf*> blocks;
  if (with_positions) blocks.push_back(&anchors.positions);
  blocks.push_back(&anchors.geometry);
  blocks.push_back(&anchors.segmentation);
  Eigen::Index dims = 0;
  for (const RowMatrixXf* b : blocks) dims += b->cols();
  RowMatrixXf out(anchors.size(), dims);
  Eigen::Index col = 0;
  for (const RowMatrixXf* b : blocks) {
    if (b->cols() == 0) continue;
    out.middleCols(col, b->cols()) = NormaliseBlock(*b);
    col += b->cols();
  }
  return out;
}

}  // namespace sg
