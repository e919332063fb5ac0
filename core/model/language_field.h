// The SuperG language field of stage 3 (paper): each SuperG j has a learnable latent f̂^l_j and the
// decoder F_L maps [f̂^l_j, x̂_j] to its CLIP-aligned feature l̂_j, L2-normalised (cosines are what
// the loss and the queries read, and unit rows keep every SuperG's share of a pixel's blend equal
// to its weight there). Positions enter normalised to the unit cube around the SuperGs, so that
// scene scale does not change what F_L sees.
//
// Store tensors: "language.latent" (S x latent), the F_L MLP "language.decoder.{w1,b1,w2,b2}"
// (core/model/mlp.h), and the constant "language.position" (S x 3, normalised centres).
#pragma once

#include <random>
#include <string>
#include <vector>

#include "core/model/mlp.h"
#include "core/optim/parameter_store.h"

namespace sg {

struct LanguageFieldShape {
  int latent = 32, hidden = 32, out = 512;
};

struct LanguageField {
  static constexpr const char* kLatent = "language.latent";
  static constexpr const char* kDecoder = "language.decoder";
  static constexpr const char* kPosition = "language.position";
  // The decoded S x out unit features every language method writes to checkpoint 3 (what queries
  // and evaluation read).
  static constexpr const char* kFeatures = "language.features";
  // S x 1: each SuperG's blend weight summed over the supervised pixels of the training views,
  // i.e. how much supervision its feature had (0: none; its feature is a guess).
  static constexpr const char* kSupport = "language.support";

  // Adds the latent (normal, sigma 0.1), F_L (nn.Linear initialisation) and the positions.
  static void AddTensors(const RowMatrix<float>& centres, const LanguageFieldShape& shape,
                         std::mt19937_64& rng, ParameterStore* store);
  // The learnable tensors in cost-block order: latent, then F_L's four.
  static std::vector<std::string> TensorNames();
  static LanguageFieldShape ReadShape(const ParameterStore& store);
};

// Centres mapped to [-1, 1]^3 by the SuperGs' bounding box (its largest side).
RowMatrix<float> NormalisedPositions(const RowMatrix<float>& centres);

// One decoding of all SuperGs, kept for the backward.
template <typename S>
struct LanguageDecoding {
  MlpWeights<S> weights;
  RowMatrix<S> input, hidden, raw;           // [latent, position], relu layer, F_L output
  Eigen::Matrix<S, Eigen::Dynamic, 1> norm;  // |raw| per row
  RowMatrix<S> features;                     // raw / |raw|
};

// `latent` S x shape.latent, `decoder` F_L's four tensors, `position` S x 3.
template <typename S>
void DecodeLanguage(const LanguageFieldShape& shape, int num_superg, const double* latent,
                    const double* const* decoder, const double* position, LanguageDecoding<S>* out);

// From dL/d features (S x out): dL/d latent (S x latent) and the F_L gradients; either may be null.
template <typename S>
void DecodeLanguageBackward(const LanguageDecoding<S>& decoding, const RowMatrix<S>& d_features,
                            RowMatrix<S>* d_latent, MlpGradients<S>* d_decoder);

}  // namespace sg
