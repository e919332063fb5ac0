#include "losses/language_cost.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace sg {
namespace {

// Pixels whose blended feature is this short have no direction: they count as cos = 0.
constexpr double kMinNorm = 1e-8;

template <typename S>
struct CosineTerms {
  double loss = 0;
  RowMatrix<S> A;        // dL/d(D)
  std::vector<S> B;      // dL/d(G), one value per SuperG pair (see the header)
};

// Where pair (j, k) sits in `pairs`, for the ascending SuperGs of one pixel starting at k_first:
// a search for the first, then a walk (the pixel's SuperGs all appear in j's row, in order).
inline uint32_t PairStart(const SuperGPairs& pairs, int j, int k_first) {
  const int32_t* row = pairs.cols.data();
  return static_cast<uint32_t>(std::lower_bound(row + pairs.offsets[j], row + pairs.offsets[j + 1], k_first) - row);
}

// Rows cut into a fixed number of chunks (not per thread), each with its own A and B, summed in
// chunk order: the result does not depend on the threads. G and B live on the view's SuperG
// pairs, so memory is linear in the pairs, not quadratic in S.
template <typename S>
CosineTerms<S> Cosines(const LanguageViewTargets& view, const SuperGPairs& pairs, const std::vector<S>& G,
                       const RowMatrix<S>& D, bool gradient) {
  const SuperGWeights& w = view.weights;
  const int R = w.rows(), S_count = static_cast<int>(D.rows()), M = static_cast<int>(D.cols());
  const int chunks = std::clamp(R / 4096, 1, 8);
  std::vector<CosineTerms<S>> parts(chunks);
  tbb::parallel_for(0, chunks, [&](int c) {
    CosineTerms<S>& part = parts[c];
    if (gradient) {
      part.A = RowMatrix<S>::Zero(S_count, M);
      part.B.assign(pairs.cols.size(), S(0));
    }
    const int r0 = static_cast<int>(int64_t{R} * c / chunks), r1 = static_cast<int>(int64_t{R} * (c + 1) / chunks);
    std::vector<uint32_t> at;  // per entry of the pixel, the pair index of (that SuperG, entry k)
    for (int r = r0; r < r1; ++r) {
      const uint32_t b = w.offsets[r], e = w.offsets[r + 1], n_entries = e - b;
      const int m = view.target_of_row[r];
      at.resize(size_t(n_entries) * n_entries);
      S n2 = 0, d = 0;
      for (uint32_t a = b; a < e; ++a) {
        const S wa = w.weight[a];
        const int ja = w.superg[a];
        d += wa * D(ja, m);
        S row = 0;
        uint32_t p = PairStart(pairs, ja, w.superg[b]);
        for (uint32_t k = b; k < e; ++k) {
          while (pairs.cols[p] < w.superg[k]) ++p;
          at[size_t(a - b) * n_entries + (k - b)] = p;
          row += S(w.weight[k]) * G[p];
        }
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
        for (uint32_t k = b; k < e; ++k) part.B[at[size_t(a - b) * n_entries + (k - b)]] += c3 * wa * S(w.weight[k]);
      }
    }
  });
  CosineTerms<S> sum = std::move(parts[0]);
  for (int c = 1; c < chunks; ++c) {
    sum.loss += parts[c].loss;
    if (gradient) {
      sum.A += parts[c].A;
      for (size_t p = 0; p < sum.B.size(); ++p) sum.B[p] += parts[c].B[p];
    }
  }
  return sum;
}

// G = F Fᵀ on the pairs of `pairs`, one value per pair.
template <typename S>
std::vector<S> PairGram(const SuperGPairs& pairs, const RowMatrix<S>& F) {
  std::vector<S> G(pairs.cols.size());
  tbb::parallel_for(0, static_cast<int>(F.rows()), [&](int j) {
    for (uint32_t k = pairs.offsets[j]; k < pairs.offsets[j + 1]; ++k) G[k] = F.row(j).dot(F.row(pairs.cols[k]));
  });
  return G;
}

// The gradients of the field's blocks (LanguageField::TensorNames order) into Ceres' buffers.
template <typename S>
void WriteFieldGradients(const RowMatrix<S>& d_latent, const MlpGradients<S>& d_decoder, double** gradients) {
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
  // Per SuperG j, the SuperGs of every pixel that sees j (the pixels transposed once), gathered
  // with a marker: work sum_r nnz_r², memory linear in S and the entries.
  const int S = w.num_superg;
  std::vector<uint32_t> start(S + 1, 0);
  for (int32_t j : w.superg) ++start[j + 1];
  for (int j = 0; j < S; ++j) start[j + 1] += start[j];
  std::vector<int32_t> pixel_of(w.entries());
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (int r = 0; r < w.rows(); ++r)
    for (uint32_t a = w.offsets[r]; a < w.offsets[r + 1]; ++a) pixel_of[fill[w.superg[a]]++] = r;
  std::vector<char> seen(S, 0);
  std::vector<int32_t> row;
  offsets.assign(1, 0);
  for (int j = 0; j < S; ++j) {
    row.clear();
    for (uint32_t e = start[j]; e < start[j + 1]; ++e) {
      const int r = pixel_of[e];
      for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k)
        if (!seen[w.superg[k]]) {
          seen[w.superg[k]] = 1;
          row.push_back(w.superg[k]);
        }
    }
    std::sort(row.begin(), row.end());
    for (int32_t k : row) seen[k] = 0;
    cols.insert(cols.end(), row.begin(), row.end());
    offsets.push_back(static_cast<uint32_t>(cols.size()));
  }
}

LanguageCosineCost::LanguageCosineCost(const LanguageViewTargets& view, const LanguageFieldShape& shape,
                                       const double* position, bool double_precision)
    : ScalarObjectiveCost({view.weights.num_superg * shape.latent, (shape.latent + 3) * shape.hidden, shape.hidden,
                           shape.hidden * shape.out, shape.out}),
      view_(view), pairs_(view.weights), shape_(shape), position_(position), double_precision_(double_precision) {
  if (view.weights.rows() == 0) throw Error("stage 3", "a view without supervised pixels");
  if (static_cast<int>(view.target_of_row.size()) != view.weights.rows() || view.targets.cols() != shape.out)
    throw Error("stage 3", "targets do not match the weights or the feature size");
}

double LanguageCosineCost::Loss(const LanguageViewTargets& view, const RowMatrix<double>& features) {
  const RowMatrix<double> T = view.targets.cast<double>();
  const SuperGPairs pairs(view.weights);
  const std::vector<double> G = PairGram(pairs, features);
  const RowMatrix<double> D = features * T.transpose();
  return Cosines(view, pairs, G, D, false).loss / std::max(1, view.weights.rows());
}

bool LanguageCosineCost::EvaluateObjective(double const* const* parameters, double* objective, double** gradients) const {
  return double_precision_ ? EvaluateAs<double>(parameters, objective, gradients)
                           : EvaluateAs<float>(parameters, objective, gradients);
}

template <typename S>
bool LanguageCosineCost::EvaluateAs(double const* const* parameters, double* objective, double** gradients) const {
  const int S_count = view_.weights.num_superg;
  LanguageDecoding<S> decoding;
  DecodeLanguage<S>(shape_, S_count, parameters[0], parameters + 1, position_, &decoding);
  const RowMatrix<S>& F = decoding.features;
  const RowMatrix<S> T = view_.targets.template cast<S>();
  const std::vector<S> G = PairGram(pairs_, F);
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
      dF.row(j) += terms.B[k] * F.row(pairs_.cols[k]);
  });
  dF /= S(R);
  RowMatrix<S> d_latent;
  MlpGradients<S> d_decoder;
  DecodeLanguageBackward(decoding, dF, gradients[0] ? &d_latent : nullptr, &d_decoder);
  WriteFieldGradients(d_latent, d_decoder, gradients);
  return true;
}


LanguageFeatureFitCost::LanguageFeatureFitCost(const RowMatrix<double>& features, const LanguageFieldShape& shape,
                                               const double* position)
    : ScalarObjectiveCost({static_cast<int>(features.rows()) * shape.latent, (shape.latent + 3) * shape.hidden,
                           shape.hidden, shape.hidden * shape.out, shape.out}),
      features_(features), shape_(shape), position_(position) {
  if (features.cols() != shape.out) throw Error("stage 3", "initial features do not match the feature size");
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
