#include "clustering/per_anchor.h"

#include <numeric>

namespace sg {

SuperGAssignment PerAnchorClustering::Cluster(const AnchorFeatures& anchors, int) {
  SuperGAssignment out;
  out.num_superg = anchors.size();
  out.superg_of_anchor.resize(static_cast<size_t>(anchors.size()));
  std::iota(out.superg_of_anchor.begin(), out.superg_of_anchor.end(), 0);
  return out;
}

}  // namespace sg
