// Random stage-3 views for the language-cost and registration tests.
#pragma once

#include <algorithm>
#include <random>
#include <vector>

#include "core/model/superg_weights.h"

namespace sg {

// A random view: `rows` pixels over S SuperGs (1 to 4 each, random blend weights) and M unit
// targets of size D.
inline LanguageViewTargets RandomView(int S, int rows, int M, int D, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.05f, 0.6f);
  std::normal_distribution<float> n(0, 1);
  LanguageViewTargets v;
  v.weights.width = rows;
  v.weights.height = 1;
  v.weights.num_superg = S;
  for (int r = 0; r < rows; ++r) {
    v.weights.pixels.push_back(r);
    std::vector<int> js(S);
    for (int j = 0; j < S; ++j) js[j] = j;
    std::shuffle(js.begin(), js.end(), rng);
    const int count = 1 + static_cast<int>(rng() % 4);
    std::sort(js.begin(), js.begin() + count);
    for (int k = 0; k < count; ++k) {
      v.weights.superg.push_back(js[k]);
      v.weights.weight.push_back(u(rng));
    }
    v.weights.offsets.push_back(static_cast<uint32_t>(v.weights.superg.size()));
    v.target_of_row.push_back(static_cast<int32_t>(rng() % M));
  }
  v.targets.resize(M, D);
  for (int k = 0; k < v.targets.size(); ++k) v.targets.data()[k] = n(rng);
  v.targets.rowwise().normalize();
  return v;
}

}  // namespace sg
