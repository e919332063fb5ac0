// SuperG purity, the headline stage-2 metric: how well SuperGs respect ground-truth instances.
#pragma once

#include <vector>

#include "clustering/clustering_method.h"

namespace sg {

// The fraction of anchors whose SuperG's majority ground-truth instance is their own. Anchors with
// gt_instance_of_anchor < 0 (no instance) neither vote nor count (which instance wins a tie does
// not change the fraction). Throws sg::Error on a size mismatch, an out-of-range SuperG or no
// labelled anchor.
double SuperGPurity(const SuperGAssignment& assignment,
                    const std::vector<int>& gt_instance_of_anchor);

}  // namespace sg
