#include "clustering/purity.h"

#include <algorithm>
#include <string>
#include <utility>

#include "core/error.h"

namespace sg {

double SuperGPurity(const SuperGAssignment& assignment,
                    const std::vector<int>& gt_instance_of_anchor) {
  const char* where = "SuperG purity";
  if (assignment.superg_of_anchor.size() != gt_instance_of_anchor.size())
    throw Error(where, std::to_string(assignment.superg_of_anchor.size()) +
                           " assigned anchors but " + std::to_string(gt_instance_of_anchor.size()) +
                           " ground-truth instances");
  // (SuperG, instance) pairs of the labelled anchors, sorted so each SuperG's instances are runs.
  std::vector<std::pair<int, int>> pairs;
  for (size_t i = 0; i < gt_instance_of_anchor.size(); ++i) {
    const int superg = assignment.superg_of_anchor[i];
    if (superg < 0 || superg >= assignment.num_superg)
      throw Error(where, "anchor " + std::to_string(i) + " has SuperG " + std::to_string(superg) +
                             " outside [0, " + std::to_string(assignment.num_superg) + ")");
    if (gt_instance_of_anchor[i] >= 0) pairs.emplace_back(superg, gt_instance_of_anchor[i]);
  }
  if (pairs.empty()) throw Error(where, "no anchor has a ground-truth instance");
  std::sort(pairs.begin(), pairs.end());
  // Anchors agreeing with their SuperG's majority = sum over SuperGs of the majority run length.
  size_t agreeing = 0;
  for (size_t begin = 0; begin < pairs.size();) {
    size_t majority = 0, end = begin;
    while (end < pairs.size() && pairs[end].first == pairs[begin].first) {
      size_t run_end = end;
      while (run_end < pairs.size() && pairs[run_end] == pairs[end]) ++run_end;
      majority = std::max(majority, run_end - end);
      end = run_end;
    }
    agreeing += majority;
    begin = end;
  }
  return static_cast<double>(agreeing) / static_cast<double>(pairs.size());
}

}  // namespace sg
