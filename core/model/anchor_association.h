// Each anchor's association over SuperGs: up to k candidate SuperGs with weights summing to 1.
// The learned clustering keeps its soft association A^(T) here (paper section 3.3: an anchor is
// associated with its k nearest SuperGs through a softmax), which stage 3 renders the language
// map through (section 3.4); a hard assignment is the case k = 1 with weight 1.
#pragma once

#include <cstdint>
#include <vector>

namespace sg {

struct AnchorAssociation {
  int k = 1;
  std::vector<int32_t> superg;  // N x k, -1 for an unused slot
  std::vector<float> weight;    // N x k, 0 in unused slots; each row sums to 1

  int anchors() const { return k > 0 ? static_cast<int>(superg.size()) / k : 0; }
  // One SuperG per anchor, weight 1.
  static AnchorAssociation Hard(const std::vector<int>& superg_of_anchor);
  // Each row's SuperG of largest weight (the first of equal ones).
  std::vector<int> Strongest() const;
  // Throws sg::Error naming `where` unless there are `anchors` rows, every used slot holds a
  // SuperG in [0, num_superg) with a finite non-negative weight, and every row sums to 1.
  void Check(int anchors, int num_superg, const char* where) const;
};

}  // namespace sg
