#include "clustering/clustering_cost.h"

#include <cmath>

#include "core/error.h"

namespace sg {

ClusteringCost::ClusteringCost(const ClusteringData& data, const ClusteringNetwork& network,
                               std::vector<int> batch, const ClusteringLossWeights& weights,
                               bool double_precision)
    : ScalarObjectiveCost(network.BlockSizes()),
      data_(data),
      network_(network),
      batch_(std::move(batch)),
      weights_(weights),
      double_precision_(double_precision) {
  if (batch_.empty()) throw Error("stage 2", "an empty anchor batch");
}

bool ClusteringCost::EvaluateObjective(double const* const* parameters, double* objective,
                                       double** gradients) const {
  return double_precision_ ? EvaluateAs<double>(parameters, objective, gradients)
                           : EvaluateAs<float>(parameters, objective, gradients);
}

template <typename S>
bool ClusteringCost::EvaluateAs(double const* const* parameters, double* objective,
                                double** gradients) const {
  const ClusteringData& d = data_;
  const int k = d.k, B = static_cast<int>(batch_.size());
  ClusteringNetwork::Trace<S> trace;
  network_.Forward(d, batch_, parameters, &trace);
  const std::vector<S>& A = trace.A.back();
  const RowMatrix<S>* centres[3] = {&trace.cx.back(), &trace.cg.back(), &trace.cs.back()};
  const RowMatrix<double>* data[3] = {&d.x, &d.g, &d.s};
  const double lambda[3] = {weights_.recon_x, weights_.recon_geometry, weights_.recon_segmentation};
  std::vector<S> dA(size_t(B) * k, S(0));
  RowMatrix<S> dc[3];
  for (int e = 0; e < 3; ++e) dc[e] = RowMatrix<S>::Zero(centres[e]->rows(), centres[e]->cols());
  double terms[4] = {0, 0, 0, 0};
  const double inv_b = 1.0 / B;
  for (int e = 0; e < 3; ++e) {
    if (data[e]->cols() == 0) continue;
    for (int b = 0; b < B; ++b) {
      const int i = batch_[b];
      Eigen::Matrix<S, 1, Eigen::Dynamic> r = data[e]->row(i).template cast<S>();
      for (int m = 0; m < k; ++m)
        r -= A[b * k + m] * centres[e]->row(d.candidates[size_t(i) * k + m]);
      const S norm = std::sqrt(r.squaredNorm() + S(1e-12));
      terms[e] += inv_b * double(norm);
      if (!gradients) continue;
      const Eigen::Matrix<S, 1, Eigen::Dynamic> u =
          r * S(lambda[e] * inv_b) / norm;  // d/dr of lambda |r| / B
      for (int m = 0; m < k; ++m) {
        const int j = d.candidates[size_t(i) * k + m];
        dA[b * k + m] -= u.dot(centres[e]->row(j));
        dc[e].row(j) -= A[b * k + m] * u;
      }
    }
  }
  for (int b = 0; b < B; ++b) {
    const int i = batch_[b];
    for (int m = 0; m < k; ++m) {
      const int j = d.candidates[size_t(i) * k + m];
      const Eigen::Matrix<S, 1, Eigen::Dynamic> r =
          d.x.row(i).template cast<S>() - centres[0]->row(j);
      const S norm = std::sqrt(r.squaredNorm() + S(1e-12));
      terms[3] += inv_b * double(A[b * k + m] * norm);
      if (!gradients) continue;
      dA[b * k + m] += S(weights_.compact * inv_b) * norm;
      dc[0].row(j) -= S(weights_.compact * inv_b) * A[b * k + m] * r / norm;
    }
  }
  *objective = lambda[0] * terms[0] + lambda[1] * terms[1] + lambda[2] * terms[2] +
               weights_.compact * terms[3];
  if (!std::isfinite(*objective)) return false;
  last_ = {terms[0], terms[1], terms[2], terms[3]};
  if (gradients)
    network_.Backward(d, batch_, parameters, trace, std::move(dA), dc[0], dc[1], dc[2], gradients);
  return true;
}

template bool ClusteringCost::EvaluateAs<float>(double const* const*, double*, double**) const;
template bool ClusteringCost::EvaluateAs<double>(double const* const*, double*, double**) const;

}  // namespace sg
