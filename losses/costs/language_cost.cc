#include "losses/costs/language_cost.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/phase_profile.h"

namespace sg {
namespace {

// Pixels whose blended feature is this short have no direction: they count as cos = 0.
constexpr double kMinNorm = 1e-8;

template <typename S>
struct CosineTerms {
  double loss = 0;
  RowMatrix<S> A, B;  // dL/d(D) and dL/d(G) collected per SuperG pair (see the header)
};

// Rows cut into a fixed number of chunks (not per thread), each with its own A and B, summed in
// chunk order: the result does not depend on the threads.
template <typename S>
CosineTerms<S> Cosines(const LanguageViewTargets& view, const RowMatrix<S>& G,
                       const RowMatrix<S>& D, bool gradient) {
  const SuperGWeights& w = view.weights;
  const int R = w.rows(), S_count = static_cast<int>(G.rows()), M = static_cast<int>(D.cols());
  // Each chunk's B is dense S x S: at most about 256 MB of them.
  const int max_chunks = static_cast<int>(std::clamp<int64_t>(
      (int64_t{256} << 20) / std::max<int64_t>(1, int64_t{S_count} * S_count * int64_t(sizeof(S))),
      1, 8));
  const int chunks = std::clamp(R / 4096, 1, gradient ? max_chunks : 8);
  std::vector<CosineTerms<S>> parts(chunks);
  tbb::parallel_for(0, chunks, [&](int c) {
    CosineTerms<S>& part = parts[c];
    if (gradient) {
      part.A = RowMatrix<S>::Zero(S_count, M);
      part.B = RowMatrix<S>::Zero(S_count, S_count);
    }
    const int r0 = static_cast<int>(int64_t{R} * c / chunks),
              r1 = static_cast<int>(int64_t{R} * (c + 1) / chunks);
    for (int r = r0; r < r1; ++r) {
      const uint32_t b = w.offsets[r], e = w.offsets[r + 1];
      const int m = view.target_of_row[r];
      S n2 = 0, d = 0;
      for (uint32_t a = b; a < e; ++a) {
        const S wa = w.weight[a];
        const int ja = w.superg[a];
        d += wa * D(ja, m);
        S row = 0;
        for (uint32_t k = b; k < e; ++k) row += S(w.weight[k]) * G(ja, w.superg[k]);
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
        const int ja = w.superg[a];
        part.A(ja, m) -= wa * inv_n;
        for (uint32_t k = b; k < e; ++k) part.B(ja, w.superg[k]) += c3 * wa * S(w.weight[k]);
      }
    }
  });
  CosineTerms<S> sum = std::move(parts[0]);
  for (int c = 1; c < chunks; ++c) {
    sum.loss += parts[c].loss;
    if (gradient) {
      sum.A += parts[c].A;
      sum.B += parts[c].B;
    }
  }
  return sum;
}

// G = F Fᵀ on the pairs of `pairs` (zero elsewhere: never read).
template <typename S>
RowMatrix<S> PairGram(const SuperGPairs& pairs, const RowMatrix<S>& F) {
  RowMatrix<S> G = RowMatrix<S>::Zero(F.rows(), F.rows());
  tbb::parallel_for(0, static_cast<int>(F.rows()), [&](int j) {
    for (uint32_t k = pairs.offsets[j]; k < pairs.offsets[j + 1]; ++k)
      G(j, pairs.cols[k]) = F.row(j).dot(F.row(pairs.cols[k]));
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
  const size_t S = static_cast<size_t>(w.num_superg);
  std::vector<uint8_t> seen(S * S, 0);  // S = 4000: 16 MB, once per view
  for (int r = 0; r < w.rows(); ++r)
    for (uint32_t a = w.offsets[r]; a < w.offsets[r + 1]; ++a)
      for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k)
        seen[w.superg[a] * S + w.superg[k]] = 1;
  offsets.assign(1, 0);
  for (size_t j = 0; j < S; ++j) {
    for (size_t k = 0; k < S; ++k)
      if (seen[j * S + k]) cols.push_back(static_cast<int32_t>(k));
    offsets.push_back(static_cast<uint32_t>(cols.size()));
  }
}

LanguageCosineCost::LanguageCosineCost(const LanguageViewTargets& view,
                                       const LanguageFieldShape& shape, const double* position,
                                       bool double_precision)
    : ScalarObjectiveCost({view.weights.num_superg * shape.latent,
                           (shape.latent + 3) * shape.hidden, shape.hidden,
                           shape.hidden * shape.out, shape.out}),
      view_(view),
      pairs_(view.weights),
      shape_(shape),
      position_(position),
      double_precision_(double_precision) {
  if (view.weights.rows() == 0) throw Error("stage 3", "a view without supervised pixels");
  if (static_cast<int>(view.target_of_row.size()) != view.weights.rows() ||
      view.targets.cols() != shape.out)
    throw Error("stage 3", "targets do not match the weights or the feature size");
}

double LanguageCosineCost::Loss(const LanguageViewTargets& view,
                                const RowMatrix<double>& features) {
  const RowMatrix<double> T = view.targets.cast<double>();
  const RowMatrix<double> G = PairGram(SuperGPairs(view.weights), features),
                          D = features * T.transpose();
  return Cosines(view, G, D, false).loss / std::max(1, view.weights.rows());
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
  const RowMatrix<S> G = PairGram(pairs_, F), D = F * T.transpose();
  const bool want = gradients != nullptr;
  CosineTerms<S> terms = Cosines(view_, G, D, want);
  const double R = view_.weights.rows();
  *objective = terms.loss / R;
  if (!std::isfinite(*objective)) return false;
  if (!want) return true;
  RowMatrix<S> dF = terms.A * T;
  tbb::parallel_for(0, S_count, [&](int j) {  // B F on the pairs (B is zero elsewhere)
    for (uint32_t k = pairs_.offsets[j]; k < pairs_.offsets[j + 1]; ++k)
      dF.row(j) += terms.B(j, pairs_.cols[k]) * F.row(pairs_.cols[k]);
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
