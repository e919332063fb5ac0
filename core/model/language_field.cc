#include "core/model/language_field.h"

#include <algorithm>

#include "core/error.h"

namespace sg {

RowMatrix<float> NormalisedPositions(const RowMatrix<float>& centres) {
  if (centres.rows() == 0) return centres;
  const Eigen::RowVector3f lo = centres.colwise().minCoeff(), hi = centres.colwise().maxCoeff();
  const float half = std::max(0.5f * (hi - lo).maxCoeff(), 1e-6f);
  const Eigen::RowVector3f mid = 0.5f * (lo + hi);
  return ((centres.rowwise() - mid) / half).eval();
}

void LanguageField::AddTensors(const RowMatrix<float>& centres, const LanguageFieldShape& shape,
                               std::mt19937_64& rng, ParameterStore* store) {
  if (centres.cols() != 3 || centres.rows() == 0)
    throw Error("stage 3", "needs SuperG centres (S x 3, S > 0)");
  const int S = static_cast<int>(centres.rows());
  std::normal_distribution<double> n(0.0, 0.1);
  std::vector<double> latent(static_cast<size_t>(S) * shape.latent);
  for (double& v : latent) v = n(rng);
  store->Add(kLatent, S, shape.latent, latent);
  AddMlp(store, kDecoder, {shape.latent + 3, shape.hidden, shape.out}, rng);
  const RowMatrix<float> p = NormalisedPositions(centres);
  store->Add(kPosition, S, 3, std::vector<double>(p.data(), p.data() + p.size()));
}

std::vector<std::string> LanguageField::TensorNames() {
  std::vector<std::string> names{kLatent};
  for (const std::string& n : MlpTensorNames(kDecoder)) names.push_back(n);
  return names;
}

LanguageFieldShape LanguageField::ReadShape(const ParameterStore& store) {
  const MlpShape mlp = ReadMlpShape(store, kDecoder);
  const TensorView latent = store.Get(kLatent), position = store.Get(kPosition);
  if (mlp.in != latent.cols + 3 || position.rows != latent.rows || position.cols != 3)
    throw Error(kDecoder, "input size does not match the latent and position tensors");
  return {static_cast<int>(latent.cols), mlp.hidden, mlp.out};
}

template <typename S>
void DecodeLanguage(const LanguageFieldShape& shape, int num_superg, const double* latent,
                    const double* const* decoder, const double* position,
                    LanguageDecoding<S>* out) {
  const int d = shape.latent;
  out->weights = MlpWeights<S>({d + 3, shape.hidden, shape.out}, decoder);
  out->input.resize(num_superg, d + 3);
  for (int j = 0; j < num_superg; ++j) {
    for (int k = 0; k < d; ++k)
      out->input(j, k) = static_cast<S>(latent[static_cast<size_t>(j) * d + k]);
    for (int k = 0; k < 3; ++k) out->input(j, d + k) = static_cast<S>(position[3 * j + k]);
  }
  out->weights.Forward(out->input, &out->raw, &out->hidden);
  // Guarded like the ScalarObjectiveCost epsilon: a zero output stays finite.
  out->norm = (out->raw.rowwise().squaredNorm().array() + S(1e-20)).sqrt();
  out->features = out->norm.cwiseInverse().asDiagonal() * out->raw;
}

template <typename S>
void DecodeLanguageBackward(const LanguageDecoding<S>& decoding, const RowMatrix<S>& d_features,
                            RowMatrix<S>* d_latent, MlpGradients<S>* d_decoder) {
  // y = r / |r|: dL/dr = (dL/dy - y (y . dL/dy)) / |r|.
  const Eigen::Matrix<S, Eigen::Dynamic, 1> dots =
      (decoding.features.array() * d_features.array()).rowwise().sum();
  const RowMatrix<S> d_raw = decoding.norm.cwiseInverse().asDiagonal() *
                             (d_features - dots.asDiagonal() * decoding.features);
  MlpGradients<S> unused;
  RowMatrix<S> d_input;
  MlpBackward(decoding.weights, decoding.input, decoding.hidden, d_raw,
              d_decoder ? d_decoder : &unused, d_latent ? &d_input : nullptr);
  if (d_latent) *d_latent = d_input.leftCols(d_input.cols() - 3);
}

#define SG_INSTANTIATE(S)                                                                     \
  template void DecodeLanguage<S>(const LanguageFieldShape&, int, const double*,              \
                                  const double* const*, const double*, LanguageDecoding<S>*); \
  template void DecodeLanguageBackward<S>(const LanguageDecoding<S>&, const RowMatrix<S>&,    \
                                          RowMatrix<S>*, MlpGradients<S>*);
SG_INSTANTIATE(float)
SG_INSTANTIATE(double)
#undef SG_INSTANTIATE

}  // namespace sg
