#include "clustering/clustering_network.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/spatial/point_index.h"

namespace sg {
namespace {

const char* const kEncoderNames[ClusteringNetwork::kNumEncoders] = {
    "clustering.f_phi", "clustering.f_varphi", "clustering.f_psi"};
constexpr const char* kAssociationName = "clustering.f_sg";

// Rows scaled so that their mean squared norm is 1 (positions about their mean).
RowMatrix<double> Standardise(const RowMatrixXf& m, bool centre) {
  RowMatrix<double> out = m.cast<double>();
  if (out.rows() == 0 || out.cols() == 0) return out;
  if (centre) out.rowwise() -= out.colwise().mean();
  const double rms = std::sqrt(out.squaredNorm() / double(out.rows()));
  if (rms > 0) out /= rms;
  return out;
}

}  // namespace

std::vector<int> FarthestPointSample(const RowMatrix<double>& points, int count) {
  const int n = static_cast<int>(points.rows());
  count = std::min(count, n);
  std::vector<int> chosen;
  if (count <= 0) return chosen;
  std::vector<double> distance(n, std::numeric_limits<double>::infinity());
  int next = 0;
  for (int c = 0; c < count; ++c) {
    chosen.push_back(next);
    int far = 0;
    for (int i = 0; i < n; ++i) {
      distance[i] = std::min(distance[i], (points.row(i) - points.row(next)).squaredNorm());
      if (distance[i] > distance[far]) far = i;
    }
    next = far;
  }
  return chosen;
}

ClusteringData PrepareClusteringData(const AnchorFeatures& anchors, int num_superg, int k) {
  const int n = anchors.size();
  if (n == 0) throw Error("stage 2", "no anchors to cluster");
  if (num_superg < 1) throw Error("stage2.num_superg", "must be at least 1");
  if (anchors.geometry.rows() != n ||
      (anchors.segmentation.cols() > 0 && anchors.segmentation.rows() != n))
    throw Error("stage 2", "anchor feature rows differ from the anchor count");
  ClusteringData d;
  d.x = Standardise(anchors.positions, true);
  d.g = Standardise(anchors.geometry, false);
  d.s = anchors.segmentation.cols() > 0 ? Standardise(anchors.segmentation, false)
                                        : RowMatrix<double>(n, 0);
  const std::vector<int> seeds = FarthestPointSample(d.x, num_superg);
  const int S = static_cast<int>(seeds.size());
  std::vector<Eigen::Vector3f> seed_points;
  for (int j : seeds) seed_points.push_back(d.x.row(j).transpose().cast<float>());
  const PointIndex index(seed_points);
  // Voronoi cells of the seeds give the initial centres; the k nearest seeds are the candidates.
  d.k = std::min(k, S);
  d.candidates.resize(size_t(n) * d.k);
  d.x0 = RowMatrix<double>::Zero(S, 3);
  d.g0 = RowMatrix<double>::Zero(S, d.g.cols());
  d.s0 = RowMatrix<double>::Zero(S, d.s.cols());
  std::vector<int> members(S, 0);
  std::vector<int> ids;
  std::vector<float> d2;
  for (int i = 0; i < n; ++i) {
    index.KNearest(d.x.row(i).transpose().cast<float>(), d.k, &ids, &d2);
    std::copy(ids.begin(), ids.end(), d.candidates.begin() + size_t(i) * d.k);
    const int j = ids[0];
    d.x0.row(j) += d.x.row(i);
    d.g0.row(j) += d.g.row(i);
    d.s0.row(j) += d.s.row(i);
    ++members[j];
  }
  for (int j = 0; j < S; ++j) {  // a seed is its own nearest seed, so every cell has a member
    d.x0.row(j) /= members[j];
    d.g0.row(j) /= members[j];
    d.s0.row(j) /= members[j];
  }
  return d;
}

ClusteringNetwork::ClusteringNetwork(const ClusteringNetworkOptions& options, int geometry_dim,
                                     int segmentation_dim)
    : options_(options), dims_{3, segmentation_dim, geometry_dim} {
  if (options.k < 1) throw Error("stage2.k", "must be at least 1");
  if (options.unrolled < 0) throw Error("stage2.unrolled_iterations", "must be >= 0");
}

bool ClusteringNetwork::enabled(Encoder e) const {
  switch (e) {
    case kPhi:
      return options_.use_f_phi;
    case kVarphi:
      return options_.use_f_varphi && dims_[kVarphi] > 0;
    case kPsi:
      return options_.use_f_psi;
    default:
      return false;
  }
}

std::vector<std::string> ClusteringNetwork::TensorNames() const {
  std::vector<std::string> names;
  for (int e = 0; e < kNumEncoders; ++e)
    if (enabled(Encoder(e)))
      for (const std::string& t : MlpTensorNames(kEncoderNames[e])) names.push_back(t);
  for (const std::string& t : MlpTensorNames(kAssociationName)) names.push_back(t);
  return names;
}

std::vector<MlpShape> ClusteringNetwork::Shapes() const {
  std::vector<MlpShape> shapes;
  int concat = 0;
  for (int e = 0; e < kNumEncoders; ++e) {
    if (enabled(Encoder(e))) shapes.push_back({dims_[e], options_.hidden, options_.hidden});
    concat += enabled(Encoder(e)) ? options_.hidden : dims_[e];
  }
  shapes.push_back({concat, options_.hidden, 1});
  return shapes;
}

std::vector<int32_t> ClusteringNetwork::BlockSizes() const {
  std::vector<int32_t> sizes;
  for (const MlpShape& s : Shapes())
    sizes.insert(sizes.end(), {s.in * s.hidden, s.hidden, s.hidden * s.out, s.out});
  return sizes;
}

void ClusteringNetwork::AddTensors(ParameterStore* store, std::mt19937_64& rng) const {
  const std::vector<MlpShape> shapes = Shapes();
  size_t next = 0;
  for (int e = 0; e < kNumEncoders; ++e)
    if (enabled(Encoder(e))) AddMlp(store, kEncoderNames[e], shapes[next++], rng);
  AddMlp(store, kAssociationName, shapes[next], rng);
}

template <typename S>
struct ClusteringNetwork::Association {
  RowMatrix<S> diff[kNumEncoders], hidden[kNumEncoders], encoded[kNumEncoders];
  RowMatrix<S> concat, sg_hidden, logits;
  MlpWeights<S> weights[kNumEncoders], sg;
  std::vector<S> A;  // rows x k
};

template <typename S>
void ClusteringNetwork::Associate(const ClusteringData& d, const std::vector<int>& batch,
                                  const double* const* params, const RowMatrix<S>& cx,
                                  const RowMatrix<S>& cs, const RowMatrix<S>& cg,
                                  Association<S>* a) const {
  const int B = static_cast<int>(batch.size()), k = d.k, rows = B * k;
  const RowMatrix<double>* data[kNumEncoders] = {&d.x, &d.s, &d.g};
  const RowMatrix<S>* centres[kNumEncoders] = {&cx, &cs, &cg};
  int block = 0, concat = 0;
  for (int e = 0; e < kNumEncoders; ++e) {
    RowMatrix<S>& diff = a->diff[e];
    diff.resize(rows, dims_[e]);
    for (int b = 0; b < B; ++b)
      for (int m = 0; m < k; ++m) {
        const int i = batch[b], j = d.candidates[size_t(i) * k + m];
        diff.row(b * k + m) = data[e]->row(i).template cast<S>() - centres[e]->row(j);
      }
    if (enabled(Encoder(e))) {
      a->weights[e] = MlpWeights<S>({dims_[e], options_.hidden, options_.hidden}, params + block);
      a->weights[e].Forward(diff, &a->encoded[e], &a->hidden[e]);
      block += 4;
    } else {
      a->encoded[e] = diff;
    }
    concat += static_cast<int>(a->encoded[e].cols());
  }
  a->concat.resize(rows, concat);
  for (int e = 0, at = 0; e < kNumEncoders; at += static_cast<int>(a->encoded[e].cols()), ++e)
    a->concat.middleCols(at, a->encoded[e].cols()) = a->encoded[e];
  a->sg = MlpWeights<S>({concat, options_.hidden, 1}, params + block);
  a->sg.Forward(a->concat, &a->logits, &a->sg_hidden);
  a->A.resize(size_t(rows));
  for (int b = 0; b < B; ++b) {
    S top = a->logits(b * k, 0);
    for (int m = 1; m < k; ++m) top = std::max(top, a->logits(b * k + m, 0));
    S sum = 0;
    for (int m = 0; m < k; ++m) sum += (a->A[b * k + m] = std::exp(a->logits(b * k + m, 0) - top));
    for (int m = 0; m < k; ++m) a->A[b * k + m] /= sum;
  }
}

namespace {

// ê_j = sum A e_i / sum A over the rows pointing at j; centres no row points at keep `previous`.
template <typename S>
void Refine(const ClusteringData& d, const std::vector<int>& batch, const std::vector<S>& A,
            const RowMatrix<double>& e, const RowMatrix<S>& previous, RowMatrix<S>* next,
            std::vector<S>* weight) {
  const int k = d.k;
  *next = RowMatrix<S>::Zero(previous.rows(), previous.cols());
  weight->assign(size_t(previous.rows()), S(0));
  for (size_t b = 0; b < batch.size(); ++b)
    for (int m = 0; m < k; ++m) {
      const int i = batch[b], j = d.candidates[size_t(i) * k + m];
      const S w = A[b * k + m];
      next->row(j) += w * e.row(i).template cast<S>();
      (*weight)[j] += w;
    }
  for (int j = 0; j < previous.rows(); ++j) {
    if ((*weight)[j] > S(0))
      next->row(j) /= (*weight)[j];
    else
      next->row(j) = previous.row(j);
  }
}

}  // namespace

template <typename S>
void ClusteringNetwork::Forward(const ClusteringData& d, const std::vector<int>& batch,
                                const double* const* params, Trace<S>* trace) const {
  const int T = options_.unrolled;
  trace->cx.assign(1, d.x0.cast<S>());
  trace->cg.assign(1, d.g0.cast<S>());
  trace->cs.assign(1, d.s0.cast<S>());
  trace->A.clear();
  std::vector<S> weight;
  for (int t = 0; t <= T; ++t) {
    Association<S> a;
    Associate(d, batch, params, trace->cx[t], trace->cs[t], trace->cg[t], &a);
    trace->A.push_back(a.A);
    if (t == T) break;
    RowMatrix<S> nx, ng, ns;
    Refine(d, batch, a.A, d.x, trace->cx[t], &nx, &weight);
    Refine(d, batch, a.A, d.g, trace->cg[t], &ng, &weight);
    Refine(d, batch, a.A, d.s, trace->cs[t], &ns, &weight);
    trace->cx.push_back(std::move(nx));
    trace->cg.push_back(std::move(ng));
    trace->cs.push_back(std::move(ns));
  }
}

template <typename S>
void ClusteringNetwork::Backward(const ClusteringData& d, const std::vector<int>& batch,
                                 const double* const* params, const Trace<S>& trace,
                                 std::vector<S> dA, RowMatrix<S> dcx, RowMatrix<S> dcg,
                                 RowMatrix<S> dcs, double** gradients) const {
  const int T = options_.unrolled, k = d.k, B = static_cast<int>(batch.size());
  const std::vector<std::string> names = TensorNames();
  const int blocks = static_cast<int>(names.size());
  std::vector<RowMatrix<S>> grad(blocks);  // accumulated over the unrolled iterations
  for (int t = T; t >= 0; --t) {
    Association<S> a;
    Associate(d, batch, params, trace.cx[t], trace.cs[t], trace.cg[t], &a);
    // Softmax over each anchor's candidates.
    RowMatrix<S> d_logits(B * k, 1);
    for (int b = 0; b < B; ++b) {
      S dot = 0;
      for (int m = 0; m < k; ++m) dot += a.A[b * k + m] * dA[b * k + m];
      for (int m = 0; m < k; ++m) d_logits(b * k + m, 0) = a.A[b * k + m] * (dA[b * k + m] - dot);
    }
    MlpGradients<S> g_sg;
    RowMatrix<S> d_concat;
    MlpBackward(a.sg, a.concat, a.sg_hidden, d_logits, &g_sg, &d_concat);
    int block = 0, at = 0;
    auto accumulate = [&](int first, const MlpGradients<S>& g) {
      const RowMatrix<S> parts[4] = {g.w1, g.b1, g.w2, g.b2};
      for (int p = 0; p < 4; ++p) {
        if (grad[first + p].size() == 0)
          grad[first + p] = RowMatrix<S>::Zero(parts[p].rows(), parts[p].cols());
        grad[first + p] += parts[p];
      }
    };
    RowMatrix<S>* d_centres[kNumEncoders] = {&dcx, &dcs, &dcg};
    for (int e = 0; e < kNumEncoders; ++e) {
      const int width = static_cast<int>(a.encoded[e].cols());
      RowMatrix<S> d_diff = d_concat.middleCols(at, width);
      at += width;
      if (enabled(Encoder(e))) {
        MlpGradients<S> g;
        RowMatrix<S> dx;
        MlpBackward(a.weights[e], a.diff[e], a.hidden[e], d_diff, &g, &dx);
        accumulate(block, g);
        block += 4;
        d_diff = dx;
      }
      // diff = e_i - ê_j: the centre gets minus the row's gradient.
      for (int b = 0; b < B; ++b)
        for (int m = 0; m < k; ++m)
          d_centres[e]->row(d.candidates[size_t(batch[b]) * k + m]) -= d_diff.row(b * k + m);
    }
    accumulate(block, g_sg);
    if (t == 0) break;  // ê^(0) is data
    // ê^(t) = Refine(A^(t-1)): d ê_j / d A_row = (e_i - ê_j) / w_j; centres without rows pass
    // through.
    std::vector<S> weight(size_t(d.superg()), S(0));
    for (int b = 0; b < B; ++b)
      for (int m = 0; m < k; ++m)
        weight[d.candidates[size_t(batch[b]) * k + m]] += trace.A[t - 1][b * k + m];
    std::vector<S> dA_prev(size_t(B) * k, S(0));
    const RowMatrix<double>* data[kNumEncoders] = {&d.x, &d.s, &d.g};
    const RowMatrix<S>* centres[kNumEncoders] = {&trace.cx[t], &trace.cs[t], &trace.cg[t]};
    for (int b = 0; b < B; ++b)
      for (int m = 0; m < k; ++m) {
        const int i = batch[b], j = d.candidates[size_t(i) * k + m];
        S sum = 0;
        for (int e = 0; e < kNumEncoders; ++e)
          sum += d_centres[e]->row(j).dot(data[e]->row(i).template cast<S>() - centres[e]->row(j));
        dA_prev[b * k + m] = sum / weight[j];
      }
    for (int e = 0; e < kNumEncoders; ++e)
      for (int j = 0; j < d.superg(); ++j)
        if (weight[j] > S(0)) d_centres[e]->row(j).setZero();
    dA = std::move(dA_prev);
  }
  for (int b = 0; b < blocks; ++b)
    if (gradients[b]) {
      if (grad[b].size() == 0) continue;  // cannot happen: every block is used at every t
      for (Eigen::Index e = 0; e < grad[b].size(); ++e) gradients[b][e] = double(grad[b].data()[e]);
    }
}

SuperGAssignment ClusteringNetwork::Assign(const ClusteringData& d,
                                           const double* const* params) const {
  std::vector<int> all(static_cast<size_t>(d.anchors()));
  for (int i = 0; i < d.anchors(); ++i) all[i] = i;
  Trace<float> trace;
  Forward(d, all, params, &trace);
  const std::vector<float>& A = trace.A.back();
  std::vector<int> raw(all.size());
  for (int i = 0; i < d.anchors(); ++i) {
    int best = 0;
    for (int m = 1; m < d.k; ++m)
      if (A[size_t(i) * d.k + m] > A[size_t(i) * d.k + best]) best = m;
    raw[i] = d.candidates[size_t(i) * d.k + best];
  }
  return CompactAssignment(raw);
}

#define SG_INSTANTIATE(S)                                                                    \
  template void ClusteringNetwork::Forward(const ClusteringData&, const std::vector<int>&,   \
                                           const double* const*, Trace<S>*) const;           \
  template void ClusteringNetwork::Backward(                                                 \
      const ClusteringData&, const std::vector<int>&, const double* const*, const Trace<S>&, \
      std::vector<S>, RowMatrix<S>, RowMatrix<S>, RowMatrix<S>, double**) const;
SG_INSTANTIATE(float)
SG_INSTANTIATE(double)
#undef SG_INSTANTIATE

}  // namespace sg
