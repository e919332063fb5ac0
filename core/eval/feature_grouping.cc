#include "core/eval/feature_grouping.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"

namespace sg {

double AdjustedRandIndex(const std::vector<int>& a, const std::vector<int>& b) {
  if (a.size() != b.size()) throw Error("AdjustedRandIndex", "labelings differ in length");
  const double n = static_cast<double>(a.size());
  if (a.size() < 2) return 1.0;
  std::map<std::pair<int, int>, double> joint;
  std::map<int, double> rows, cols;
  for (size_t i = 0; i < a.size(); ++i) {
    joint[{a[i], b[i]}] += 1;
    rows[a[i]] += 1;
    cols[b[i]] += 1;
  }
  auto pairs = [](double m) { return m * (m - 1) / 2; };
  double index = 0, sum_rows = 0, sum_cols = 0;
  for (const auto& [key, m] : joint) index += pairs(m);
  for (const auto& [key, m] : rows) sum_rows += pairs(m);
  for (const auto& [key, m] : cols) sum_cols += pairs(m);
  const double expected = sum_rows * sum_cols / pairs(n);
  const double maximum = 0.5 * (sum_rows + sum_cols);
  if (maximum == expected) return 1.0;  // both trivial partitions
  return (index - expected) / (maximum - expected);
}

std::vector<int> GroupByCosine(const float* f, int dim, int plane, const std::vector<int>& pixels,
                               double threshold) {
  const int n = static_cast<int>(pixels.size());
  Eigen::MatrixXf x(n, dim);
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < dim; ++c) x(i, c) = f[size_t(c) * plane + pixels[i]];
    x.row(i) /= std::max(x.row(i).norm(), 1e-12f);
  }
  std::vector<int> label(n, -1);
  std::vector<Eigen::VectorXf> sums;  // per group: sum of member directions
  auto best = [&](int i, float* similarity) {
    int arg = -1;
    float top = -2;
    for (size_t g = 0; g < sums.size(); ++g) {
      const float s = x.row(i).dot(sums[g]) / std::max(sums[g].norm(), 1e-12f);
      if (s > top) top = s, arg = static_cast<int>(g);
    }
    *similarity = top;
    return arg;
  };
  for (int i = 0; i < n; ++i) {
    float s;
    const int g = best(i, &s);
    if (g >= 0 && s > threshold) {
      label[i] = g;
      sums[g] += x.row(i).transpose();
    } else {
      label[i] = static_cast<int>(sums.size());
      sums.push_back(x.row(i).transpose());
    }
  }
  // Leaders depend on the order pixels come in: groups whose mean directions still match above the
  // threshold are merged (repeatedly, most similar pair first), then every pixel moves to its most
  // similar group mean.
  for (;;) {
    int a = -1, b = -1;
    float top = static_cast<float>(threshold);
    for (size_t g = 0; g < sums.size(); ++g)
      for (size_t h = g + 1; h < sums.size(); ++h) {
        const float s = sums[g].dot(sums[h]) / std::max(sums[g].norm() * sums[h].norm(), 1e-12f);
        if (s > top) top = s, a = static_cast<int>(g), b = static_cast<int>(h);
      }
    if (a < 0) break;
    sums[a] += sums[b];
    sums.erase(sums.begin() + b);
  }
  for (int i = 0; i < n; ++i) {
    float s;
    label[i] = best(i, &s);
  }
  return label;
}

}  // namespace sg
