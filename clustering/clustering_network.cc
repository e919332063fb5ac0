#include "clustering/clustering_network.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "clustering/anchor_groups.h"
#include "clustering/network_kernels.h"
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
  // Fixed blocks, each with its first farthest point, reduced in block order: the same choice as
  // one serial scan (the first point of largest distance), whatever the number of threads.
  constexpr int kBlock = 4096;
  const int blocks = (n + kBlock - 1) / kBlock;
  std::vector<int> block_far(blocks);
  int next = 0;
  for (int c = 0; c < count; ++c) {
    chosen.push_back(next);
    const Eigen::RowVectorXd from = points.row(next);
    tbb::parallel_for(0, blocks, [&](int b) {
      const int begin = b * kBlock, end = std::min(n, begin + kBlock);
      int far = begin;
      for (int i = begin; i < end; ++i) {
        distance[i] = std::min(distance[i], (points.row(i) - from).squaredNorm());
        if (distance[i] > distance[far]) far = i;
      }
      block_far[b] = far;
    });
    int far = block_far[0];
    for (int b = 1; b < blocks; ++b)
      if (distance[block_far[b]] > distance[far]) far = block_far[b];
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

namespace {

template <typename S>
using Row = Eigen::Matrix<S, 1, Eigen::Dynamic>;
template <typename S>
using Col = Eigen::Matrix<S, Eigen::Dynamic, 1>;
using ConstMap = Eigen::Map<const RowMatrix<double>>;

// Anchors per chunk: a chunk's activations (k candidate rows per anchor) stay in the L2 cache.
constexpr int kChunk = 256;

// The network's weights rearranged for batched evaluation, by exact algebra:
//  - every first layer that sees a difference (an encoder's, or F_sg's slice of a switched-off
//    encoder) is linear in it, (e_i - ê_j) W = e_i W - ê_j W, so it is applied once per anchor
//    and once per centre instead of once per candidate row;
//  - an encoder's output layer feeds only F_sg's first layer, so the two fold into
//    M_e = W2_e W1_sg,e and one bias c = b1_sg + sum_e b2_e W1_sg,e.
// F_sg's pre-activation on row (i, j) is then, with P = e W per anchor and Q = ê W per centre,
//   sum_(e on) relu(P_e,i - Q_e,j + b1_e) M_e + c + sum_(e off) (P_e,i - Q_e,j).
template <typename S>
struct Folded {
  struct Projection {
    int column, dim;  // the columns it reads of the stacked [x | f^s | f^g]
    int slot;         // the encoder's block of hidden units, or -1: adds into F_sg's pre-activation
    int concat;       // first row of the encoder's slice of W1_sg
    int block;        // first parameter block of the encoder's MLP (slot >= 0)
    RowMatrix<S> w;   // dim x hidden
  };
  std::vector<Projection> projections;
  int hidden = 0, slots = 0, concat = 0, sg_block = 0;
  RowMatrix<S> b1;     // slots x hidden: the encoders' first-layer biases
  RowMatrix<S> M, Mt;  // (slots * hidden) x hidden, and its transpose
  Row<S> c;
  Col<S> w2;  // F_sg's output layer (its bias is common to an anchor's candidates: A ignores it)
};

template <typename S>
Folded<S> Fold(const ClusteringNetwork& net, const double* const* params) {
  Folded<S> f;
  const int h = f.hidden = net.options().hidden;
  const int column[ClusteringNetwork::kNumEncoders] = {0, 3,
                                                       3 + net.dim(ClusteringNetwork::kVarphi)};
  for (int e = 0; e < ClusteringNetwork::kNumEncoders; ++e) {
    const bool on = net.enabled(ClusteringNetwork::Encoder(e));
    f.concat += on ? h : net.dim(ClusteringNetwork::Encoder(e));
    f.slots += on;
    f.sg_block += on ? 4 : 0;
  }
  const ConstMap w1_sg(params[f.sg_block], f.concat, h);
  RowMatrix<double> M(f.slots * h, h);
  Row<double> c = Eigen::Map<const Row<double>>(params[f.sg_block + 1], h);
  f.b1.resize(f.slots, h);
  for (int e = 0, block = 0, slot = 0, at = 0; e < ClusteringNetwork::kNumEncoders; ++e) {
    const int dim = net.dim(ClusteringNetwork::Encoder(e));
    if (net.enabled(ClusteringNetwork::Encoder(e))) {
      const auto slice = w1_sg.middleRows(at, h);
      f.projections.push_back(
          {column[e], dim, slot, at, block, ConstMap(params[block], dim, h).template cast<S>()});
      f.b1.row(slot) = Eigen::Map<const Row<double>>(params[block + 1], h).template cast<S>();
      M.middleRows(slot * h, h).noalias() = ConstMap(params[block + 2], h, h) * slice;
      c.noalias() += Eigen::Map<const Row<double>>(params[block + 3], h) * slice;
      block += 4;
      ++slot;
      at += h;
    } else {
      if (dim > 0)
        f.projections.push_back(
            {column[e], dim, -1, at, -1, w1_sg.middleRows(at, dim).template cast<S>()});
      at += dim;
    }
  }
  f.M = M.cast<S>();
  f.Mt = f.M.transpose();
  f.c = c.cast<S>();
  f.w2 = Eigen::Map<const Col<double>>(params[f.sg_block + 2], h).template cast<S>();
  return f;
}

// Gradients with respect to the folded weights (w per projection), summed over rows.
template <typename S>
struct FoldedGradients {
  RowMatrix<S> M, b1;
  Row<S> c;
  Col<S> w2;
  S b2 = 0;
  std::vector<RowMatrix<S>> w;

  explicit FoldedGradients(const Folded<S>& f)
      : M(RowMatrix<S>::Zero(f.M.rows(), f.M.cols())),
        b1(RowMatrix<S>::Zero(f.b1.rows(), f.b1.cols())),
        c(Row<S>::Zero(f.hidden)),
        w2(Col<S>::Zero(f.hidden)) {
    for (const auto& p : f.projections) w.push_back(RowMatrix<S>::Zero(p.w.rows(), p.w.cols()));
  }
  void Add(const FoldedGradients& o) {
    M += o.M;
    b1 += o.b1;
    c += o.c;
    w2 += o.w2;
    b2 += o.b2;
    for (size_t p = 0; p < w.size(); ++p) w[p] += o.w[p];
  }
};

// Back to the parameter blocks, through M_e = W2_e W1_sg,e and c = b1_sg + sum_e b2_e W1_sg,e.
template <typename S>
void Unfold(const Folded<S>& f, const double* const* params, const FoldedGradients<S>& g,
            double** gradients) {
  const int h = f.hidden;
  auto write = [&](int block, const RowMatrix<double>& value) {
    if (gradients[block])
      Eigen::Map<RowMatrix<double>>(gradients[block], value.rows(), value.cols()) = value;
  };
  const ConstMap w1_sg(params[f.sg_block], f.concat, h);
  const RowMatrix<double> dc = g.c.template cast<double>();
  RowMatrix<double> d_w1_sg = RowMatrix<double>::Zero(f.concat, h);
  for (size_t p = 0; p < f.projections.size(); ++p) {
    const auto& proj = f.projections[p];
    if (proj.slot < 0) {
      d_w1_sg.middleRows(proj.concat, proj.dim) = g.w[p].template cast<double>();
      continue;
    }
    const auto slice = w1_sg.middleRows(proj.concat, h);
    const RowMatrix<double> dM = g.M.middleRows(proj.slot * h, h).template cast<double>();
    write(proj.block, g.w[p].template cast<double>());
    write(proj.block + 1, g.b1.row(proj.slot).template cast<double>());
    write(proj.block + 2, dM * slice.transpose());
    write(proj.block + 3, dc * slice.transpose());
    d_w1_sg.middleRows(proj.concat, h) = ConstMap(params[proj.block + 2], h, h).transpose() * dM +
                                         ConstMap(params[proj.block + 3], 1, h).transpose() * dc;
  }
  write(f.sg_block, d_w1_sg);
  write(f.sg_block + 1, dc);
  write(f.sg_block + 2, g.w2.template cast<double>());
  write(f.sg_block + 3, RowMatrix<double>::Constant(1, 1, double(g.b2)));
}

// C = A B, or C += A B, for row-major blocks (network_kernels.h).
template <typename A, typename B, typename C>
void Product(const A& a, const B& b, C&& c, bool accumulate) {
  MultiplyAdd(static_cast<int>(c.rows()), static_cast<int>(c.cols()), static_cast<int>(a.cols()),
              a.data(), a.outerStride(), 1, b.data(), b.outerStride(), c.data(), c.outerStride(),
              accumulate);
}
// C += Aᵀ B for row-major blocks A and B.
template <typename A, typename B, typename C>
void TransposedProduct(const A& a, const B& b, C&& c) {
  MultiplyAdd(static_cast<int>(c.rows()), static_cast<int>(c.cols()), static_cast<int>(a.rows()),
              a.data(), 1, a.outerStride(), b.data(), b.outerStride(), c.data(), c.outerStride(),
              true);
}

// Q = ê W for every projection: S x (projections * hidden).
template <typename S>
void ProjectCentres(const Folded<S>& f, const RowMatrix<S>& centres, RowMatrix<S>* Q) {
  Q->resize(centres.rows(), Eigen::Index(f.projections.size()) * f.hidden);
  for (size_t p = 0; p < f.projections.size(); ++p) {
    const auto& proj = f.projections[p];
    Product(centres.middleCols(proj.column, proj.dim), proj.w,
            Q->middleCols(p * f.hidden, f.hidden), false);
  }
}

int BatchSize(const ClusteringData& d, const std::vector<int>& batch) {
  return batch.empty() ? d.anchors() : static_cast<int>(batch.size());
}

// One chunk of anchors with its k candidate rows each: the gathered inputs, the activations of
// one association and what its backward needs, sized for kChunk anchors. One per thread, kept
// between calls, so that the passes allocate nothing.
template <typename S>
struct Chunk {
  int first = 0, count = 0;  // batch positions [first, first + count)
  std::vector<int> superg;   // per row: the candidate j
  RowMatrix<S> X;            // per anchor: e_i, stacked
  RowMatrix<S> H;            // per row: the encoders' hidden units
  RowMatrix<S> hidden;       // per row: F_sg's hidden units
  Col<S> logits, d_logits;
  std::vector<S> A, dA;
  RowMatrix<S> d_pre, d_H, d_P;

  static Chunk& ForThisThread(const Folded<S>& f, int k, int stacked) {
    static thread_local Chunk c;
    const int rows = kChunk * k, h = f.hidden, width = f.slots * f.hidden;
    c.superg.resize(size_t(rows));
    c.X.resize(kChunk, stacked);
    c.H.resize(rows, width);
    c.hidden.resize(rows, h);
    c.logits.resize(rows);
    c.d_logits.resize(rows);
    c.A.resize(size_t(rows));
    c.dA.resize(size_t(rows));
    c.d_pre.resize(rows, h);
    c.d_H.resize(rows, width);
    c.d_P.resize(kChunk, h);
    return c;
  }
  int rows(int k) const { return count * k; }
};

template <typename S>
void Gather(const ClusteringData& d, const std::vector<int>& batch, int first, int count,
            Chunk<S>* c) {
  const int k = d.k, ds = static_cast<int>(d.s.cols()), dg = static_cast<int>(d.g.cols());
  c->first = first;
  c->count = count;
  for (int a = 0; a < count; ++a) {
    const int i = batch.empty() ? first + a : batch[first + a];
    S* e = c->X.row(a).data();
    for (int col = 0; col < 3; ++col) e[col] = S(d.x(i, col));
    for (int col = 0; col < ds; ++col) e[3 + col] = S(d.s(i, col));
    for (int col = 0; col < dg; ++col) e[3 + ds + col] = S(d.g(i, col));
    for (int m = 0; m < k; ++m) c->superg[size_t(a) * k + m] = d.candidates[size_t(i) * k + m];
  }
}

// A over the chunk's rows from the anchors' projections P and the centres' Q.
template <typename S>
void Associate(const Folded<S>& f, int k, const RowMatrix<S>& projected, const RowMatrix<S>& Q,
               Chunk<S>* c) {
  const int R = c->rows(k), h = f.hidden;
  const S* P = projected.row(c->first).data();
  auto H = c->H.topRows(R);
  auto hidden = c->hidden.topRows(R);
  for (size_t p = 0; p < f.projections.size(); ++p) {
    const int slot = f.projections[p].slot;
    if (slot < 0) continue;
    CandidateDifferences(R, k, h, P + p * h, projected.cols(), Q.data() + p * h, Q.cols(),
                         c->superg.data(), f.b1.row(slot).data(), H.data() + slot * h, H.cols(),
                         false);
  }
  if (f.slots > 0)
    Product(H, f.M, hidden, false);
  else
    hidden.setZero();
  for (size_t p = 0; p < f.projections.size(); ++p)
    if (f.projections[p].slot < 0)
      CandidateDifferences(R, k, h, P + p * h, projected.cols(), Q.data() + p * h, Q.cols(),
                           c->superg.data(), static_cast<const S*>(nullptr), hidden.data(),
                           hidden.cols(), true);
  AddBiasRelu(R, h, f.c.data(), hidden.data(), hidden.cols());
  c->logits.head(R).noalias() = hidden * f.w2;
  // Softmax over each anchor's candidates.
  for (int a = 0; a < c->count; ++a) {
    const S* logit = c->logits.data() + a * k;
    S* A = c->A.data() + size_t(a) * k;
    S top = logit[0];
    for (int m = 1; m < k; ++m) top = std::max(top, logit[m]);
    S sum = 0;
    for (int m = 0; m < k; ++m) sum += (A[m] = std::exp(logit[m] - top));
    for (int m = 0; m < k; ++m) A[m] /= sum;
  }
}

// From dL/dA over the chunk's rows (c->dA): the folded weights' gradients into g and dL/dQ into
// dQ (both summed over the rows). Needs the chunk's Associate.
template <typename S>
void BackwardChunk(const Folded<S>& f, int k, Chunk<S>* c, FoldedGradients<S>* g,
                   typename GroupPartials<S>::Map* dQ) {
  const int R = c->rows(k), h = f.hidden;
  for (int a = 0; a < c->count; ++a) {
    const S* A = c->A.data() + size_t(a) * k;
    const S* dA = c->dA.data() + size_t(a) * k;
    S dot = 0;
    for (int m = 0; m < k; ++m) dot += A[m] * dA[m];
    for (int m = 0; m < k; ++m) c->d_logits[a * k + m] = A[m] * (dA[m] - dot);
  }
  const auto hidden = c->hidden.topRows(R);
  const auto d_logits = c->d_logits.head(R);
  g->w2.noalias() += hidden.transpose() * d_logits;
  g->b2 += d_logits.sum();
  auto d_pre = c->d_pre.topRows(R);
  d_pre.noalias() = d_logits * f.w2.transpose();
  KeepActive(R, h, hidden.data(), hidden.cols(), d_pre.data(), d_pre.cols());
  g->c += d_pre.colwise().sum();
  auto d_H = c->d_H.topRows(R);
  if (f.slots > 0) {
    const auto H = c->H.topRows(R);
    TransposedProduct(H, d_pre, g->M);
    Product(d_pre, f.Mt, d_H, false);
    KeepActive(R, static_cast<int>(H.cols()), H.data(), H.cols(), d_H.data(), d_H.cols());
  }
  auto d_P = c->d_P.topRows(c->count);
  for (size_t p = 0; p < f.projections.size(); ++p) {
    const auto& proj = f.projections[p];
    // dL/d(P_i - Q_j) per row: the encoder's first-layer pre-activation, or F_sg's.
    const S* dZ = proj.slot >= 0 ? d_H.data() + proj.slot * h : d_pre.data();
    ScatterDifferences(R, k, h, dZ, proj.slot >= 0 ? d_H.cols() : d_pre.cols(), d_P.data(),
                       d_P.cols(), dQ->data() + p * h, dQ->cols(), c->superg.data());
    if (proj.slot >= 0) g->b1.row(proj.slot) += d_P.colwise().sum();
    TransposedProduct(c->X.topRows(c->count).middleCols(proj.column, proj.dim), d_P, g->w[p]);
  }
}

template <typename S>
RowMatrix<S> StackedInitialCentres(const ClusteringData& d) {
  RowMatrix<double> c(d.superg(), d.stacked_dim());
  c << d.x0, d.s0, d.g0;
  return c.cast<S>();
}

}  // namespace

template <typename S>
void ClusteringNetwork::Forward(const ClusteringData& d, const std::vector<int>& batch,
                                const double* const* params, Trace<S>* trace) const {
  const Folded<S> f = Fold<S>(*this, params);
  const int T = options_.unrolled, k = d.k, B = BatchSize(d, batch), D = d.stacked_dim(),
            superg = d.superg(), h = f.hidden;
  const AnchorGroups groups(B, int64_t(superg) * (D + 1));
  trace->projected.resize(B, Eigen::Index(f.projections.size()) * h);
  groups.ParallelFor([&](int, int begin, int end) {
    Chunk<S>& c = Chunk<S>::ForThisThread(f, k, D);
    for (int first = begin; first < end; first += kChunk) {
      Gather(d, batch, first, std::min(kChunk, end - first), &c);
      for (size_t p = 0; p < f.projections.size(); ++p)
        Product(c.X.topRows(c.count).middleCols(f.projections[p].column, f.projections[p].dim),
                f.projections[p].w, trace->projected.block(first, p * h, c.count, h), false);
    }
  });
  trace->centres.assign(1, StackedInitialCentres<S>(d));
  trace->weight.clear();
  trace->A.resize(size_t(B) * k);
  GroupPartials<S>& partials = trace->partials;  // per group: [sum A e_i | sum A] per centre
  partials.Resize(groups.size(), superg, D + 1);
  RowMatrix<S> Q, sums;
  for (int t = 0;; ++t) {
    const RowMatrix<S>& centres = trace->centres[t];
    ProjectCentres(f, centres, &Q);
    const bool last = t == T;
    groups.ParallelFor([&](int g, int begin, int end) {
      Chunk<S>& c = Chunk<S>::ForThisThread(f, k, D);
      S* partial = last ? nullptr : partials.Zeroed(g).data();  // S x (D + 1)
      for (int first = begin; first < end; first += kChunk) {
        Gather(d, batch, first, std::min(kChunk, end - first), &c);
        Associate(f, k, trace->projected, Q, &c);
        if (last) {
          std::copy(c.A.begin(), c.A.begin() + c.rows(k), trace->A.begin() + size_t(first) * k);
          continue;
        }
        for (int r = 0; r < c.rows(k); ++r) {
          S* sum = partial + size_t(c.superg[r]) * (D + 1);
          const S* e = c.X.row(r / k).data();
          const S w = c.A[r];
          for (int col = 0; col < D; ++col) sum[col] += w * e[col];
          sum[D] += w;
        }
      }
    });
    if (last) break;
    // ê_j = sum A e_i / sum A over the rows pointing at j; centres no row points at keep theirs.
    partials.Sum(&sums);
    RowMatrix<S> next(superg, D);
    std::vector<S> weight(superg);
    for (int j = 0; j < superg; ++j) {
      weight[j] = sums(j, D);
      if (weight[j] > S(0))
        next.row(j) = sums.row(j).head(D) / weight[j];
      else
        next.row(j) = centres.row(j);
    }
    trace->centres.push_back(std::move(next));
    trace->weight.push_back(std::move(weight));
  }
}

template <typename S>
void ClusteringNetwork::Backward(const ClusteringData& d, const std::vector<int>& batch,
                                 const double* const* params, Trace<S>* scratch,
                                 const std::vector<S>& dA, const RowMatrix<S>& d_centres,
                                 double** gradients) const {
  const Folded<S> f = Fold<S>(*this, params);
  const int T = options_.unrolled, k = d.k, B = BatchSize(d, batch), D = d.stacked_dim(),
            superg = d.superg(), h = f.hidden;
  const int width = static_cast<int>(f.projections.size()) * h;
  const AnchorGroups groups(B, int64_t(superg) * width);
  std::vector<FoldedGradients<S>> sums(groups.size(), FoldedGradients<S>(f));  // over all t
  const Trace<S>& trace = *scratch;
  GroupPartials<S>& dQ_partials = scratch->partials;
  dQ_partials.Resize(groups.size(), superg, width);
  FoldedGradients<S> total(f);          // receives the centres' side of the first layers
  RowMatrix<S> Q, dQ, grad, grad_next;  // dL/dê^(t), dL/dê^(t+1)
  for (int t = T; t >= 0; --t) {
    ProjectCentres(f, trace.centres[t], &Q);
    groups.ParallelFor([&](int g, int begin, int end) {
      Chunk<S>& c = Chunk<S>::ForThisThread(f, k, D);
      typename GroupPartials<S>::Map dQ_partial = dQ_partials.Zeroed(g);
      for (int first = begin; first < end; first += kChunk) {
        Gather(d, batch, first, std::min(kChunk, end - first), &c);
        Associate(f, k, trace.projected, Q, &c);
        if (t == T) {
          std::copy(dA.begin() + size_t(first) * k, dA.begin() + size_t(first + c.count) * k,
                    c.dA.begin());
        } else {
          // ê^(t+1)_j = sum A e_i / w_j: d ê_j / d A_row = (e_i - ê_j) / w_j.
          for (int r = 0; r < c.rows(k); ++r) {
            const int j = c.superg[r];
            const S w = trace.weight[t][j];
            const S* e = c.X.row(r / k).data();
            const S* centre = trace.centres[t + 1].row(j).data();
            const S* dc = grad_next.row(j).data();
            S dot = 0;
            for (int col = 0; col < D; ++col) dot += dc[col] * (e[col] - centre[col]);
            c.dA[r] = w > S(0) ? dot / w : S(0);
          }
        }
        BackwardChunk(f, k, &c, &sums[g], &dQ_partial);
      }
    });
    dQ_partials.Sum(&dQ);
    // dL/dê^(t): what ê^(t+1) passes through for centres without rows, plus the first layers'.
    if (t == T) {
      grad = d_centres;
    } else {
      grad = grad_next;
      for (int j = 0; j < superg; ++j)
        if (trace.weight[t][j] > S(0)) grad.row(j).setZero();
    }
    for (size_t p = 0; p < f.projections.size(); ++p) {
      const auto& proj = f.projections[p];
      const auto dq = dQ.middleCols(p * h, h);
      grad.middleCols(proj.column, proj.dim).noalias() += dq * proj.w.transpose();
      total.w[p].noalias() += trace.centres[t].middleCols(proj.column, proj.dim).transpose() * dq;
    }
    grad_next.swap(grad);
  }
  for (const FoldedGradients<S>& s : sums) total.Add(s);
  Unfold(f, params, total, gradients);
}

template <typename S>
std::unique_ptr<ClusteringNetwork::Trace<S>> ClusteringNetwork::TakeTrace() const {
  std::lock_guard<std::mutex> lock(traces_mutex_);
  auto& pool = [this]() -> std::vector<std::unique_ptr<Trace<S>>>& {
    if constexpr (std::is_same_v<S, float>)
      return float_traces_;
    else
      return double_traces_;
  }();
  if (pool.empty()) return std::make_unique<Trace<S>>();
  std::unique_ptr<Trace<S>> trace = std::move(pool.back());
  pool.pop_back();
  return trace;
}

template <typename S>
void ClusteringNetwork::ReturnTrace(std::unique_ptr<Trace<S>> trace) const {
  std::lock_guard<std::mutex> lock(traces_mutex_);
  if constexpr (std::is_same_v<S, float>)
    float_traces_.push_back(std::move(trace));
  else
    double_traces_.push_back(std::move(trace));
}

SuperGAssignment ClusteringNetwork::Assign(const ClusteringData& d,
                                           const double* const* params) const {
  std::unique_ptr<Trace<float>> trace = TakeTrace<float>();
  Forward(d, {}, params, trace.get());
  const int n = d.anchors(), k = d.k;
  std::vector<int> raw(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const float* A = trace->A.data() + size_t(i) * k;
    raw[i] = d.candidates[size_t(i) * k + (std::max_element(A, A + k) - A)];
  }
  SuperGAssignment out = CompactAssignment(raw);
  // The soft association in the compacted ids. A candidate that is no anchor's strongest has no
  // SuperG left: its share is dropped and the row renormalised, so rows still sum to 1.
  std::vector<int> compact(size_t(d.superg()), -1);
  for (int i = 0; i < n; ++i) compact[raw[i]] = out.superg_of_anchor[i];
  AnchorAssociation& a = out.association;
  a.k = k;
  a.superg.assign(size_t(n) * k, -1);
  a.weight.assign(size_t(n) * k, 0.0f);
  for (int i = 0; i < n; ++i) {
    double sum = 0;
    for (int c = 0; c < k; ++c) {
      const size_t e = size_t(i) * k + c;
      const int j = compact[d.candidates[e]];
      if (j < 0) continue;
      a.superg[e] = j;
      a.weight[e] = trace->A[e];
      sum += trace->A[e];
    }
    for (int c = 0; c < k; ++c) a.weight[size_t(i) * k + c] /= static_cast<float>(sum);
  }
  ReturnTrace(std::move(trace));
  return out;
}

#define SG_INSTANTIATE(S)                                                                     \
  template void ClusteringNetwork::Forward(const ClusteringData&, const std::vector<int>&,    \
                                           const double* const*, Trace<S>*) const;            \
  template void ClusteringNetwork::Backward(                                                  \
      const ClusteringData&, const std::vector<int>&, const double* const*, Trace<S>*,        \
      const std::vector<S>&, const RowMatrix<S>&, double**) const;                            \
  template std::unique_ptr<ClusteringNetwork::Trace<S>> ClusteringNetwork::TakeTrace() const; \
  template void ClusteringNetwork::ReturnTrace(std::unique_ptr<Trace<S>>) const;
SG_INSTANTIATE(float)
SG_INSTANTIATE(double)
#undef SG_INSTANTIATE

}  // namespace sg
