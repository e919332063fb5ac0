#include "clustering/clustering_cost.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "clustering/anchor_groups.h"
#include "core/error.h"
#include "core/phase_profile.h"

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
  // The objective is a mean over the batch, so its order is free: ascending indices read the
  // anchors' features in memory order.
  std::sort(batch_.begin(), batch_.end());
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
  const int k = d.k, B = static_cast<int>(batch_.size()), D = d.stacked_dim();
  struct Lease {  // a trace of the network's, given back however the evaluation ends
    const ClusteringNetwork& network;
    std::unique_ptr<ClusteringNetwork::Trace<S>> trace;
    ~Lease() { network.ReturnTrace(std::move(trace)); }
  } lease{network_, network_.template TakeTrace<S>()};
  ClusteringNetwork::Trace<S>& trace = *lease.trace;
  ScopedPhase forward("network forward (T refinements)");
  network_.Forward(d, batch_, parameters, &trace);
  forward.Stop();
  ScopedPhase loss("reconstruction and compactness losses");
  const std::vector<S>& A = trace.A;
  const RowMatrix<S>& centres = trace.centres.back();
  struct Block {
    const RowMatrix<double>* data;
    int column;  // in the stacked centres
    double lambda;
  };
  const Block blocks[3] = {{&d.x, 0, weights_.recon_x},
                           {&d.g, d.g_column(), weights_.recon_geometry},
                           {&d.s, d.s_column(), weights_.recon_segmentation}};
  const double inv_b = 1.0 / B;
  const S compact = S(weights_.compact * inv_b);
  std::vector<S> dA(gradients ? size_t(B) * k : 0);
  const AnchorGroups groups(B, gradients ? int64_t(d.superg()) * D : 0);
  GroupPartials<S>& d_centres = trace.partials;  // per group: dL/dê^(T)
  d_centres.Resize(groups.size(), d.superg(), D);
  std::vector<std::array<double, 4>> terms(groups.size());
  groups.ParallelFor([&](int g, int begin, int end) {
    std::array<double, 4>& term = terms[g];
    term.fill(0);
    S* dc = gradients ? d_centres.Zeroed(g).data() : nullptr;  // the group's dL/dê, S x D
    std::vector<S> r(size_t(std::max(D, 3)));
    for (int b = begin; b < end; ++b) {
      const int i = batch_[b];
      const int* candidates = &d.candidates[size_t(i) * k];
      const S* a = &A[size_t(b) * k];
      for (int e = 0; e < 3; ++e) {
        const int dim = static_cast<int>(blocks[e].data->cols()), column = blocks[e].column;
        if (dim == 0) continue;
        const double* x = blocks[e].data->row(i).data();
        for (int c = 0; c < dim; ++c) r[c] = S(x[c]);
        for (int m = 0; m < k; ++m) {
          const S* centre = centres.row(candidates[m]).data() + column;
          for (int c = 0; c < dim; ++c) r[c] -= a[m] * centre[c];
        }
        S squared = 0;
        for (int c = 0; c < dim; ++c) squared += r[c] * r[c];
        const S norm = std::sqrt(squared + S(1e-12));
        term[e] += inv_b * double(norm);
        if (!dc) continue;
        const S scale = S(blocks[e].lambda * inv_b) / norm;  // d/dr of lambda |r| / B is scale r
        for (int m = 0; m < k; ++m) {
          const S* centre = centres.row(candidates[m]).data() + column;
          S* d_centre = dc + size_t(candidates[m]) * D + column;
          S dot = 0;
          for (int c = 0; c < dim; ++c) {
            dot += r[c] * centre[c];
            d_centre[c] -= a[m] * scale * r[c];
          }
          dA[size_t(b) * k + m] -= scale * dot;
        }
      }
      const double* x = d.x.row(i).data();
      for (int m = 0; m < k; ++m) {
        const S* centre = centres.row(candidates[m]).data();
        for (int c = 0; c < 3; ++c) r[c] = S(x[c]) - centre[c];
        const S norm = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + S(1e-12));
        term[3] += inv_b * double(a[m] * norm);
        if (!dc) continue;
        dA[size_t(b) * k + m] += compact * norm;
        S* d_centre = dc + size_t(candidates[m]) * D;
        for (int c = 0; c < 3; ++c) d_centre[c] -= compact * a[m] * r[c] / norm;
      }
    }
  });
  double sum[4] = {0, 0, 0, 0};
  for (const std::array<double, 4>& term : terms)
    for (int t = 0; t < 4; ++t) sum[t] += term[t];
  *objective = blocks[0].lambda * sum[0] + blocks[1].lambda * sum[1] + blocks[2].lambda * sum[2] +
               weights_.compact * sum[3];
  if (!std::isfinite(*objective)) return false;
  last_ = {sum[0], sum[1], sum[2], sum[3]};
  loss.Stop();
  if (gradients) {
    const ScopedPhase backward("network backward");
    RowMatrix<S> dc;
    d_centres.Sum(&dc);
    network_.Backward(d, batch_, parameters, &trace, dA, dc, gradients);
  }
  return true;
}

template bool ClusteringCost::EvaluateAs<float>(double const* const*, double*, double**) const;
template bool ClusteringCost::EvaluateAs<double>(double const* const*, double*, double**) const;

}  // namespace sg
