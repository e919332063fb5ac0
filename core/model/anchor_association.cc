#include "core/model/anchor_association.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace sg {

AnchorAssociation AnchorAssociation::Hard(const std::vector<int>& superg_of_anchor) {
  AnchorAssociation a;
  a.superg.assign(superg_of_anchor.begin(), superg_of_anchor.end());
  a.weight.assign(superg_of_anchor.size(), 1.0f);
  return a;
}

std::vector<int> AnchorAssociation::Strongest() const {
  std::vector<int> out(static_cast<size_t>(anchors()));
  for (size_t i = 0; i < out.size(); ++i) {
    int best = 0;
    for (int c = 1; c < k; ++c)
      if (weight[i * k + c] > weight[i * k + best]) best = c;
    out[i] = superg[i * k + best];
  }
  return out;
}

void AnchorAssociation::Check(int n, int num_superg, const char* where) const {
  if (k < 1 || superg.size() != weight.size() || superg.size() != size_t(n) * size_t(k))
    throw Error(where, "expected " + std::to_string(n) + " anchors x " + std::to_string(k) +
                           " candidate SuperGs and weights");
  for (int i = 0; i < n; ++i) {
    double sum = 0;
    for (int c = 0; c < k; ++c) {
      const size_t e = size_t(i) * k + c;
      const bool used = superg[e] >= 0;
      if (superg[e] >= num_superg || (used && !(weight[e] >= 0 && std::isfinite(weight[e]))) ||
          (!used && weight[e] != 0))
        throw Error(where, "bad candidate SuperG or weight at anchor " + std::to_string(i));
      sum += weight[e];
    }
    if (std::abs(sum - 1) > 1e-4)
      throw Error(where, "weights of anchor " + std::to_string(i) + " sum to " +
                             std::to_string(sum) + ", not 1");
  }
}

}  // namespace sg
