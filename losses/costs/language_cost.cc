#include "losses/costs/language_cost.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "core/error.h"
#include "core/phase_profile.h"

namespace sg {
namespace {

// Pixels whose blended feature is this short have no direction: they count as cos = 0.
constexpr double kMinNorm = 1e-8;

// Values on the SuperG pairs of a view (G and B below): an S x S matrix while S² values are
// small, else one value per pair. At S = 11k SuperGs (every anchor its own) a dense one is 480 MB
// of floats zeroed on every step, and at real-scene anchor counts it does not fit at all.
template <typename S>
class PairValues {
 public:
  explicit PairValues(const SuperGPairs& pairs) : pairs_(&pairs), dense_(pairs.Dense(sizeof(S))) {
    const size_t n = pairs.superg();
    values_.assign(dense_ ? n * n : pairs.size(), S(0));
  }
  S& at(size_t index) { return values_[index]; }
  S at(size_t index) const { return values_[index]; }
  // The per-pair form's indices of pairs (j, ks[i]), i < n, ks ascending and every pair present:
  // a search that moves on from the previous find (exponential, then binary).
  void Indices(int j, const int32_t* ks, int n, size_t* out) const {
    const int32_t* cols = pairs_->cols.data();
    const int32_t *lo = cols + pairs_->offsets[j], *end = cols + pairs_->offsets[j + 1];
    for (int i = 0; i < n; ++i) {
      ptrdiff_t span = 1;
      while (span < end - lo && lo[span] < ks[i]) span *= 2;
      lo = std::lower_bound(lo, lo + std::min<ptrdiff_t>(span + 1, end - lo), ks[i]);
      out[i] = static_cast<size_t>(lo - cols);
    }
  }
  // The index of pair `slot` of row j (pairs.cols[slot] is its k).
  size_t AtSlot(int j, uint32_t slot) const {
    return dense_ ? size_t(j) * pairs_->superg() + pairs_->cols[slot] : slot;
  }
  PairValues& operator+=(const PairValues& o) {
    for (size_t e = 0; e < values_.size(); ++e) values_[e] += o.values_[e];
    return *this;
  }
  size_t bytes() const { return values_.size() * sizeof(S); }
  bool dense() const { return dense_; }

 private:
  const SuperGPairs* pairs_;
  bool dense_;
  std::vector<S> values_;
};

template <typename S>
struct CosineTerms {
  double loss = 0;
  RowMatrix<S> A;                  // dL/d(D)
  std::optional<PairValues<S>> B;  // dL/d(G) collected per SuperG pair (see the header)
};

// Rows cut into a fixed number of chunks (not per thread), each with its own A and B, summed in
// chunk order: the result does not depend on the threads.
template <typename S>
CosineTerms<S> Cosines(const LanguageViewTargets& view, const SuperGPairs& pairs,
                       const PairValues<S>& G, const RowMatrix<S>& D, bool gradient) {
  const SuperGWeights& w = view.weights;
  const int R = w.rows(), S_count = pairs.superg(), M = static_cast<int>(D.cols());
  // Each chunk has its own B: at most about 256 MB of them.
  const int max_chunks = static_cast<int>(std::clamp<int64_t>(
      (int64_t{256} << 20) / std::max<int64_t>(1, static_cast<int64_t>(G.bytes())), 1, 8));
  const int chunks = std::clamp(R / 4096, 1, gradient ? max_chunks : 8);
  std::vector<CosineTerms<S>> parts(chunks);
  // The rows [r0, r1) into `part`; index_of(a, k) is the value index of the pair of entries a
  // and k, after prepare(b, n) for a row of n entries from b.
  auto sweep = [&](CosineTerms<S>& part, int r0, int r1, auto&& prepare, auto&& index_of) {
    for (int r = r0; r < r1; ++r) {
      const uint32_t b = w.offsets[r], e = w.offsets[r + 1];
      prepare(b, static_cast<int>(e - b));
      const int m = view.target_of_row[r];
      S n2 = 0, d = 0;
      for (uint32_t a = b; a < e; ++a) {
        const S wa = w.weight[a];
        d += wa * D(w.superg[a], m);
        S row = 0;
        for (uint32_t k = b; k < e; ++k) row += S(w.weight[k]) * G.at(index_of(a, k));
        n2 += wa * row;
      }
      const S n = std::sqrt(std::max(n2, S(0)));
      if (n < kMinNorm) {
        part.loss += 1;
        continue;
      }
      part.loss += 1 - d / n;
      if (!gradient) continue;
      // d(1 - d/n)/dD_am = -W_ra / n and d/dG_ab = d W_ra W_rb / (2 n³); B keeps twice the
      // latter, since G = F Fᵀ turns a symmetric dL/dG into dL/dF = 2 dL/dG F = B F.
      const S inv_n = 1 / n, c3 = d * inv_n * inv_n * inv_n;
      for (uint32_t a = b; a < e; ++a) {
        const S wa = w.weight[a];
        part.A(w.superg[a], m) -= wa * inv_n;
        for (uint32_t k = b; k < e; ++k) part.B->at(index_of(a, k)) += c3 * wa * S(w.weight[k]);
      }
    }
  };
  tbb::parallel_for(0, chunks, [&](int c) {
    CosineTerms<S>& part = parts[c];
    if (gradient) {
      part.A = RowMatrix<S>::Zero(S_count, M);
      part.B.emplace(pairs);
    }
    const int r0 = static_cast<int>(int64_t{R} * c / chunks),
              r1 = static_cast<int>(int64_t{R} * (c + 1) / chunks);
    if (G.dense()) {
      sweep(
          part, r0, r1, [](uint32_t, int) {},
          [&](uint32_t a, uint32_t k) { return size_t(w.superg[a]) * S_count + w.superg[k]; });
      return;
    }
    // Per pair: each row's n² indices found once, for both passes.
    std::vector<size_t> index;
    uint32_t base = 0;
    int n = 0;
    sweep(
        part, r0, r1,
        [&](uint32_t b, int n_r) {
          base = b, n = n_r;
          index.resize(size_t(n) * n);
          for (int i = 0; i < n; ++i) G.Indices(w.superg[b + i], &w.superg[b], n, &index[i * n]);
        },
        [&](uint32_t a, uint32_t k) { return index[(a - base) * n + (k - base)]; });
  });
  CosineTerms<S> sum = std::move(parts[0]);
  for (int c = 1; c < chunks; ++c) {
    sum.loss += parts[c].loss;
    if (gradient) {
      sum.A += parts[c].A;
      *sum.B += *parts[c].B;
    }
  }
  return sum;
}

// G = F Fᵀ on the pairs of `pairs` (nothing else is read).
template <typename S>
PairValues<S> PairGram(const SuperGPairs& pairs, const RowMatrix<S>& F) {
  PairValues<S> G(pairs);
  tbb::parallel_for(0, static_cast<int>(F.rows()), [&](int j) {
    for (uint32_t k = pairs.offsets[j]; k < pairs.offsets[j + 1]; ++k)
      G.at(G.AtSlot(j, k)) = F.row(j).dot(F.row(pairs.cols[k]));
  });
  return G;
}

// The gradients of the field's blocks (LanguageField::TensorNames order) into Ceres' buffers.
template <typename S>
void WriteFieldGradients(const RowMatrix<S>& d_latent, const MlpGradients<S>& d_decoder,
                         double** gradients) {
  auto put = [](const auto& m, double* out) {
    if (!out) return;
    for (Eigen::Index k = 0; k < m.size(); ++k) out[k] = static_cast<double>(m.data()[k]);
  };
  put(d_latent, gradients[0]);
  put(d_decoder.w1, gradients[1]);
  put(d_decoder.b1, gradients[2]);
  put(d_decoder.w2, gradients[3]);
  put(d_decoder.b2, gradients[4]);
}

}  // namespace

SuperGPairs::SuperGPairs(const SuperGWeights& w) {
  // Per SuperG j, the SuperGs of the rows holding j, each taken once (a stamp per SuperG):
  // O(sum_r nnz_r²) work and memory in S plus the pairs, not in S².
  const int S = w.num_superg;
  std::vector<uint32_t> row_start(S + 1, 0), rows_of;
  for (int32_t j : w.superg) ++row_start[j + 1];
  for (int j = 0; j < S; ++j) row_start[j + 1] += row_start[j];
  rows_of.resize(w.superg.size());
  {
    std::vector<uint32_t> fill(row_start.begin(), row_start.end() - 1);
    for (int r = 0; r < w.rows(); ++r)
      for (uint32_t a = w.offsets[r]; a < w.offsets[r + 1]; ++a) rows_of[fill[w.superg[a]]++] = r;
  }
  std::vector<int32_t> stamp(S, -1);
  offsets.assign(1, 0);
  for (int j = 0; j < S; ++j) {
    const size_t first = cols.size();
    for (uint32_t q = row_start[j]; q < row_start[j + 1]; ++q) {
      const int r = static_cast<int>(rows_of[q]);
      for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k)
        if (stamp[w.superg[k]] != j) {
          stamp[w.superg[k]] = j;
          cols.push_back(w.superg[k]);
        }
    }
    std::sort(cols.begin() + first, cols.end());
    offsets.push_back(static_cast<uint32_t>(cols.size()));
  }
}

bool SuperGPairs::Dense(size_t bytes) const {
  const size_t n = superg();
  return n * n * bytes <= dense_limit;
}

LanguageCosineCost::LanguageCosineCost(const LanguageViewTargets& view,
                                       const LanguageFieldShape& shape, const double* position,
                                       bool double_precision, size_t dense_limit)
    : ScalarObjectiveCost({view.weights.num_superg * shape.latent,
                           (shape.latent + 3) * shape.hidden, shape.hidden,
                           shape.hidden * shape.out, shape.out}),
      view_(view),
      pairs_(view.weights),
      shape_(shape),
      position_(position),
      double_precision_(double_precision) {
  pairs_.dense_limit = dense_limit;
  if (view.weights.rows() == 0) throw Error("stage 3", "a view without supervised pixels");
  if (static_cast<int>(view.target_of_row.size()) != view.weights.rows() ||
      view.targets.cols() != shape.out)
    throw Error("stage 3", "targets do not match the weights or the feature size");
}

double LanguageCosineCost::Loss(const LanguageViewTargets& view,
                                const RowMatrix<double>& features) {
  const RowMatrix<double> T = view.targets.cast<double>();
  const SuperGPairs pairs(view.weights);
  const PairValues<double> G = PairGram(pairs, features);
  const RowMatrix<double> D = features * T.transpose();
  return Cosines(view, pairs, G, D, false).loss / std::max(1, view.weights.rows());
}

bool LanguageCosineCost::EvaluateObjective(double const* const* parameters, double* objective,
                                           double** gradients) const {
  return double_precision_ ? EvaluateAs<double>(parameters, objective, gradients)
                           : EvaluateAs<float>(parameters, objective, gradients);
}

template <typename S>
bool LanguageCosineCost::EvaluateAs(double const* const* parameters, double* objective,
                                    double** gradients) const {
  const int S_count = view_.weights.num_superg;
  ScopedPhase decode("decode SuperG features (MLP)");
  LanguageDecoding<S> decoding;
  DecodeLanguage<S>(shape_, S_count, parameters[0], parameters + 1, position_, &decoding);
  decode.Stop();
  ScopedPhase cosine("cosine loss through W");
  const RowMatrix<S>& F = decoding.features;
  const RowMatrix<S> T = view_.targets.template cast<S>();
  const PairValues<S> G = PairGram(pairs_, F);
  const RowMatrix<S> D = F * T.transpose();
  const bool want = gradients != nullptr;
  CosineTerms<S> terms = Cosines(view_, pairs_, G, D, want);
  const double R = view_.weights.rows();
  *objective = terms.loss / R;
  if (!std::isfinite(*objective)) return false;
  if (!want) return true;
  RowMatrix<S> dF = terms.A * T;
  tbb::parallel_for(0, S_count, [&](int j) {  // B F on the pairs (B is zero elsewhere)
    for (uint32_t k = pairs_.offsets[j]; k < pairs_.offsets[j + 1]; ++k)
      dF.row(j) += terms.B->at(terms.B->AtSlot(j, k)) * F.row(pairs_.cols[k]);
  });
  dF /= S(R);
  cosine.Stop();
  const ScopedPhase backward("decoder backward");
  RowMatrix<S> d_latent;
  MlpGradients<S> d_decoder;
  DecodeLanguageBackward(decoding, dF, gradients[0] ? &d_latent : nullptr, &d_decoder);
  WriteFieldGradients(d_latent, d_decoder, gradients);
  return true;
}

LanguageFeatureFitCost::LanguageFeatureFitCost(const RowMatrix<double>& features,
                                               const LanguageFieldShape& shape,
                                               const double* position)
    : ScalarObjectiveCost({static_cast<int>(features.rows()) * shape.latent,
                           (shape.latent + 3) * shape.hidden, shape.hidden,
                           shape.hidden * shape.out, shape.out}),
      features_(features),
      shape_(shape),
      position_(position) {
  if (features.cols() != shape.out)
    throw Error("stage 3", "initial features do not match the feature size");
  for (Eigen::Index j = 0; j < features.rows(); ++j) fitted_ += features.row(j).squaredNorm() > 0;
  if (fitted_ == 0) throw Error("stage 3", "no SuperG has an initial feature");
}

bool LanguageFeatureFitCost::EvaluateObjective(double const* const* parameters, double* objective,
                                               double** gradients) const {
  const int S = static_cast<int>(features_.rows());
  LanguageDecoding<double> decoding;
  DecodeLanguage<double>(shape_, S, parameters[0], parameters + 1, position_, &decoding);
  // Zero rows of a contribute nothing (their dot products are 0, so L counts them as 1 - 0 in
  // neither term: subtract their count).
  const double dots = (decoding.features.array() * features_.array()).sum();
  *objective = 1.0 - dots / fitted_;
  if (!std::isfinite(*objective)) return false;
  if (!gradients) return true;
  const RowMatrix<double> dF = -features_ / double(fitted_);
  RowMatrix<double> d_latent;
  MlpGradients<double> d_decoder;
  DecodeLanguageBackward(decoding, dF, gradients[0] ? &d_latent : nullptr, &d_decoder);
  WriteFieldGradients(d_latent, d_decoder, gradients);
  return true;
}

}  // namespace sg
