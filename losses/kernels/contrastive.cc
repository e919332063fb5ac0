#include "losses/kernels/contrastive.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>

namespace sg {

std::vector<std::vector<std::vector<int>>> SingleLevels(int num_groups) {
  std::vector<std::vector<std::vector<int>>> levels(num_groups);
  for (int p = 0; p < num_groups; ++p) levels[p] = {{p}};
  return levels;
}

std::vector<std::vector<std::vector<int>>> CorrelationLevels(const Eigen::MatrixXi& correlation) {
  const int n = static_cast<int>(correlation.rows());
  std::vector<std::vector<std::vector<int>>> levels(n);
  for (int p = 0; p < n; ++p) {
    std::map<int, std::vector<int>, std::greater<int>> by_value;
    for (int q = 0; q < n; ++q)
      if (correlation(p, q) > 0) by_value[correlation(p, q)].push_back(q);
    for (auto& [value, members] : by_value) levels[p].push_back(std::move(members));
    // p shares all its own masks, so it sits in the first level; a patch without masks has none.
    if (levels[p].empty() ||
        std::find(levels[p][0].begin(), levels[p][0].end(), p) == levels[p][0].end())
      levels[p].insert(levels[p].begin(), std::vector<int>{p});
  }
  return levels;
}

template <typename S>
double ContrastiveLoss(const S* f, int D, int pixels, const ContrastiveGroups& g, double weight,
                       S* gradient) {
  const int G = g.num_groups;
  std::vector<int> members;  // pixels that belong to a group (and are sampled)
  for (int t = 0; t < pixels; ++t)
    if (g.group_of_pixel[t] >= 0 && g.group_of_pixel[t] < G &&
        g.sample.Takes(static_cast<uint64_t>(t)))
      members.push_back(t);
  const int M = static_cast<int>(members.size());
  if (M == 0 || G == 0) return 0.0;
  const size_t plane = static_cast<size_t>(pixels);

  // Normalised features, prototypes and temperatures, in the render's precision (S); sums of
  // the loss in double.
  using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  Matrix hat(M, D);
  Eigen::MatrixXd u_sum = Eigen::MatrixXd::Zero(G, D);
  std::vector<double> inv_norm(M);
  std::vector<int> count(G, 0);
  tbb::parallel_for(tbb::blocked_range<int>(0, M, 4096), [&](const tbb::blocked_range<int>& range) {
    for (int m = range.begin(); m < range.end(); ++m) {
      const int t = members[m];
      double n2 = 0;
      for (int c = 0; c < D; ++c) n2 += double(f[c * plane + t]) * double(f[c * plane + t]);
      inv_norm[m] = 1.0 / std::sqrt(n2 + 1e-12);
      for (int c = 0; c < D; ++c)
        hat(m, c) = static_cast<S>(double(f[c * plane + t]) * inv_norm[m]);
    }
  });
  for (int m = 0; m < M; ++m) {  // in pixel order: the sums do not depend on the threads
    const int q = g.group_of_pixel[members[m]];
    for (int c = 0; c < D; ++c) u_sum(q, c) += double(f[c * plane + members[m]]) * inv_norm[m];
    ++count[q];
  }
  int active = 0;
  for (int q = 0; q < G; ++q)
    if (count[q] > 0) u_sum.row(q) /= count[q], ++active;
  const Eigen::MatrixXd& u = u_sum;
  std::vector<double> inv_tau(G, 0.0), spread(G, 0.0), distance(M);
  tbb::parallel_for(tbb::blocked_range<int>(0, M, 4096), [&](const tbb::blocked_range<int>& range) {
    for (int m = range.begin(); m < range.end(); ++m)
      distance[m] =
          (hat.row(m).template cast<double>() - u.row(g.group_of_pixel[members[m]])).norm();
  });
  for (int m = 0; m < M; ++m) spread[g.group_of_pixel[members[m]]] += distance[m];
  for (int q = 0; q < G; ++q) {
    if (count[q] == 0) continue;
    const double phi = 10.0 * spread[q] / (count[q] * std::log(count[q] + 10.0));
    inv_tau[q] = 1.0 / std::clamp(phi, g.temperature_min, g.temperature_max);
  }
  // The softmax runs over the groups with pixels: the others get a logit far below any other
  // (their exp is 0) through their bias.
  Vector inv_tau_vector(G), bias(G);
  for (int q = 0; q < G; ++q) {
    inv_tau_vector[q] = static_cast<S>(inv_tau[q]);
    bias[q] = count[q] > 0 ? S(0) : S(-1e30);
  }
  const Matrix u_scaled = (inv_tau_vector.asDiagonal() * u.cast<S>()).eval();  // row q: u_q / tau_q

  // Each group's levels without the groups that have no pixels, flattened: level k of group p is
  // entry k of level_range[p] .. level_range[p + 1], its groups members[level_begin[k] ..
  // level_begin[k + 1]), each weighing level_weight[k] (w^(d-1) / |R_d|, d counting non-empty
  // levels). total[p] is the sum of all coefficients of a pixel of p, one level weight per level.
  std::vector<int> level_range(G + 1, 0), level_begin(1, 0), members_of_levels;
  std::vector<S> level_weight;
  std::vector<double> total(G, 0.0);
  for (int p = 0; p < G; ++p) {
    double weight_of_level = 1;
    if (count[p] > 0)
      for (const std::vector<int>& level : g.levels[p]) {
        int in_level = 0;
        for (int r : level)
          if (count[r] > 0) members_of_levels.push_back(r), ++in_level;
        if (in_level == 0) continue;
        level_begin.push_back(static_cast<int>(members_of_levels.size()));
        level_weight.push_back(static_cast<S>(weight_of_level / in_level));
        total[p] += weight_of_level;
        weight_of_level /= g.level_weight_base;
      }
    level_range[p + 1] = static_cast<int>(level_weight.size());
  }

  // Per pixel: l_t, and d l_t / d z into e; chunks are reduced in order.
  constexpr int kChunk = 512;
  const int chunks = (M + kChunk - 1) / kChunk;
  std::vector<double> chunk_loss(chunks, 0.0);
  std::vector<Matrix> chunk_du(gradient ? chunks : 0);
  Matrix d_hat = gradient ? Matrix::Zero(M, D) : Matrix();
  tbb::parallel_for(0, chunks, [&](int chunk) {
    const int begin = chunk * kChunk, n = std::min(M, begin + kChunk) - begin;
    // Logits of every pixel of the chunk against every prototype, in one product; then the
    // softmax's exponentials in one vectorised pass.
    Matrix z = hat.middleRows(begin, n) * u_scaled.transpose();  // n x G
    z.rowwise() += bias.transpose();
    // Shifted in place by each row's maximum: the exponentials then run over plain storage,
    // which Eigen vectorises (over the broadcast expression it called the scalar expf).
    const Vector z_max = z.rowwise().maxCoeff();
    z.colwise() -= z_max;
    Matrix e = z.array().exp().matrix();
    const Vector sum = e.rowwise().sum();
    for (int row = 0; row < n; ++row) {
      const int p = g.group_of_pixel[members[begin + row]];
      const double lse = std::log(double(sum[row]));  // of the shifted logits
      const double pixel_weight = 1.0 / (double(active) * count[p]);
      // L^t(r) = lse - z_r, so a level's largest L^t is at its smallest logit, and a clamped
      // term max(L^t(r), L^t(r')) takes the smaller logit. d l / d z_q = (sum of coefficients)
      // softmax_q - coefficient_q: e becomes it, in place.
      const S* z_row = &z(row, 0);
      S* e_row = &e(row, 0);
      if (gradient)
        for (int q = 0; q < G; ++q) e_row[q] *= static_cast<S>(pixel_weight * total[p] / sum[row]);
      double chosen = 0;  // sum over the terms of coefficient x logit
      S previous_min = 0;
      int previous_arg = -1;
      for (int k = level_range[p]; k < level_range[p + 1]; ++k) {
        const S w = level_weight[k], step = static_cast<S>(pixel_weight) * w;
        S level_min = std::numeric_limits<S>::infinity();
        int level_arg = -1;
        double level_sum = 0;
        for (int m = level_begin[k]; m < level_begin[k + 1]; ++m) {
          const int r = members_of_levels[m];
          const S z_r = z_row[r];
          if (z_r < level_min) level_min = z_r, level_arg = r;
          const bool clamped = previous_arg >= 0 && previous_min < z_r;
          level_sum += double(clamped ? previous_min : z_r);
          if (gradient) e_row[clamped ? previous_arg : r] -= step;
        }
        chosen += double(w) * level_sum;
        previous_min = level_min;
        previous_arg = level_arg;
      }
      chunk_loss[chunk] += pixel_weight * (total[p] * lse - chosen);
    }
    if (!gradient) return;
    d_hat.middleRows(begin, n).noalias() = e * u_scaled;
    chunk_du[chunk].noalias() =
        (e * inv_tau_vector.asDiagonal()).transpose() * hat.middleRows(begin, n);
  });
  double loss = 0;
  for (double v : chunk_loss) loss += v;
  if (!gradient) return loss;

  Matrix du = Matrix::Zero(G, D);
  for (const Matrix& c : chunk_du) du += c;
  tbb::parallel_for(tbb::blocked_range<int>(0, M, 4096), [&](const tbb::blocked_range<int>& range) {
    for (int m = range.begin(); m < range.end(); ++m) {
      const int t = members[m], q = g.group_of_pixel[t];
      // Through f / sqrt(|f|² + eps): df = s (dh - h (h . dh)), s = 1 / sqrt(|f|² + eps).
      double dot = 0;
      for (int c = 0; c < D; ++c) {
        d_hat(m, c) += du(q, c) / S(count[q]);
        dot += double(hat(m, c)) * double(d_hat(m, c));
      }
      for (int c = 0; c < D; ++c)
        gradient[c * plane + t] +=
            static_cast<S>(weight * inv_norm[m] * (double(d_hat(m, c)) - double(hat(m, c)) * dot));
    }
  });
  return loss;
}

template double ContrastiveLoss(const float*, int, int, const ContrastiveGroups&, double, float*);
template double ContrastiveLoss(const double*, int, int, const ContrastiveGroups&, double, double*);

}  // namespace sg
