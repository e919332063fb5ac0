// The feature space the non-learned clusterings (kmeans, vccs) work in: the blocks x, f^g and f^s
// brought to a common scale so that each block weighs the same in a squared Euclidean distance,
// whatever its dimension or units.
#pragma once

#include "clustering/clustering_method.h"

namespace sg {

// `block` centred on its mean row and divided by the root-mean-square norm of the centred rows,
// so the mean squared row norm is 1 (a constant block stays all zero). Invariant to scaling and
// shifting the block; for positions this is the overall standard deviation times sqrt(3).
RowMatrixXf NormaliseBlock(const RowMatrixXf& block);

// N x (3 + |f^g| + D_s) = [x | f^g | f^s], or without x, every non-empty block normalised.
RowMatrixXf NormalisedFeatures(const AnchorFeatures& anchors, bool with_positions);

}  // namespace sg
