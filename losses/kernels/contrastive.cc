#include "losses/kernels/contrastive.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <functional>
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

namespace {

// Uniform in [0, 1) from a pixel index and a seed (splitmix64's finaliser).
double PixelHash(uint64_t t, uint64_t seed) {
  uint64_t h = t * 0x9E3779B97F4A7C15ULL ^ seed;
  h ^= h >> 30;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 27;
  h *= 0x94D049BB133111EBULL;
  h ^= h >> 31;
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

}  // namespace

template <typename S>
double ContrastiveLoss(const S* f, int D, int pixels, const ContrastiveGroups& g, double weight,
                       S* gradient) {
  const int G = g.num_groups;
  const bool sampled = g.sample_fraction < 1.0;
  std::vector<int> members;  // pixels that belong to a group (and are sampled)
  for (int t = 0; t < pixels; ++t)
    if (g.group_of_pixel[t] >= 0 && g.group_of_pixel[t] < G &&
        (!sampled || PixelHash(static_cast<uint64_t>(t), g.sample_seed) < g.sample_fraction))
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

  // Per pixel: l_t and the coefficients it puts on each L^t(r); chunks are reduced in order.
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
    std::vector<std::pair<int, double>> coefficients;  // (group, coefficient) of one pixel
    for (int row = 0; row < n; ++row) {
      const int p = g.group_of_pixel[members[begin + row]];
      const double lse = std::log(double(sum[row]));  // of the shifted logits
      auto loss_of = [&](int r) { return lse - double(z(row, r)); };
      coefficients.clear();
      double l = 0, level_weight = 1;
      double previous_max = 0;
      int previous_arg = -1;
      for (const std::vector<int>& level : g.levels[p]) {
        int in_level = 0;
        for (int r : level) in_level += count[r] > 0;
        if (in_level == 0) continue;
        const double w = level_weight / in_level;
        double level_max = -1e300;
        int level_arg = -1;
        for (int r : level) {
          if (count[r] == 0) continue;
          const double v = loss_of(r);
          if (v > level_max) level_max = v, level_arg = r;
          const bool clamped = previous_arg >= 0 && previous_max > v;
          l += w * (clamped ? previous_max : v);
          coefficients.emplace_back(clamped ? previous_arg : r, w);
        }
        previous_max = level_max;
        previous_arg = level_arg;
        level_weight /= g.level_weight_base;
      }
      const double pixel_weight = 1.0 / (double(active) * count[p]);
      chunk_loss[chunk] += pixel_weight * l;
      if (!gradient) continue;
      // d l / d z_q = (sum of coefficients) softmax_q - coefficient_q: e becomes it, in place.
      double total = 0;
      for (const auto& [q, c] : coefficients) total += c;
      e.row(row) *= static_cast<S>(pixel_weight * total / double(sum[row]));
      for (const auto& [q, c] : coefficients) e(row, q) -= static_cast<S>(pixel_weight * c);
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
