// Stage-1 feature-field evaluation: grouping rendered per-pixel features by cosine similarity and
// comparing the groups with ground-truth labels by the adjusted Rand index.
#pragma once

#include <vector>

namespace sg {

// Hubert-Arabie adjusted Rand index of two labelings of the same items (labels >= 0): 1 for
// identical partitions, about 0 for independent ones. Defined as 1 when both put everything in
// one group.
double AdjustedRandIndex(const std::vector<int>& a, const std::vector<int>& b);

// Groups the given pixels of a planar feature map (dim x plane) so that pixels whose normalised
// features have cosine > `threshold` go together: leader clustering in pixel order (a pixel joins
// the most similar existing group whose mean direction it matches above the threshold, else it
// starts one), merging of groups whose mean directions match above the threshold, then one pass
// that moves every pixel to its most similar group mean. Deterministic.
// Returns a group per listed pixel.
std::vector<int> GroupByCosine(const float* features, int dim, int plane,
                               const std::vector<int>& pixels, double threshold);

}  // namespace sg
