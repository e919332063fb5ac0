// The stage-3 objective of one training view (paper: L_Lang = 1 - cos(L̂, L) over the masked
// pixels), as a Ceres cost over the language field's tensors (LanguageField::TensorNames) in the
// scalar-objective form:
//   L = 1/R sum_r (1 - cos(L̂_r, t_r)),   L̂_r = sum_j W_rj l̂_j,
// where r runs over the view's pixels under an instance mask, t_r is that mask's CLIP feature
// and W the frozen pixel-to-SuperG weights (core/model/superg_weights.h).
//
// Evaluated without forming L̂: with G = l̂ l̂ᵀ and D = l̂ Tᵀ (S x masks),
// |L̂_r|² = sum_ab W_ra W_rb G_ab and L̂_r . t_r = sum_a W_ra D_a,m(r). G is computed only on the
// SuperG pairs that share a pixel of the view (SuperGPairs, found once per view), so a step costs
// O(512 (pairs + S masks) + sum_r nnz_r²) instead of O(512 sum_r nnz_r); the gradient
// dL/dl̂ = A T + B l̂ collects per-pixel terms into A (S x masks) and B (on the pairs). G and B are
// kept S x S while that is at most 2 GB, else one value per pair (slower lookups, memory in the
// pairs), so that S in the hundreds of thousands (every anchor its own SuperG) still fits.
#pragma once

#include <vector>

#include "core/model/language_field.h"
#include "core/model/superg_weights.h"
#include "losses/costs/scalar_objective_cost.h"

namespace sg {

// The SuperG pairs (j, k) that share a pixel of a view, j = k included: compressed rows over j,
// k ascending.
struct SuperGPairs {
  explicit SuperGPairs(const SuperGWeights& weights);
  int superg() const { return static_cast<int>(offsets.size()) - 1; }
  size_t size() const { return cols.size(); }
  // Whether per-pair values are kept S x S dense (S² values of `bytes` each within
  // dense_limit) or one per pair: the same numbers either way.
  bool Dense(size_t bytes) const;
  static constexpr size_t kDenseLimit = size_t{2} << 30;
  std::vector<uint32_t> offsets;  // S + 1
  std::vector<int32_t> cols;
  size_t dense_limit = kDenseLimit;
};

class LanguageCosineCost : public ScalarObjectiveCost {
 public:
  // `view` and `position` (S x 3, the constant language.position tensor) must outlive the cost.
  // `dense_limit`: SuperGPairs::dense_limit (tests pass 0 to take the per-pair form).
  LanguageCosineCost(const LanguageViewTargets& view, const LanguageFieldShape& shape,
                     const double* position, bool double_precision = false,
                     size_t dense_limit = SuperGPairs::kDenseLimit);

  // The loss of given unit SuperG features F (S x D) on a view, without the decoder: what the
  // cost evaluates, exposed for checks and for methods that produce F directly.
  static double Loss(const LanguageViewTargets& view, const RowMatrix<double>& features);

 protected:
  bool EvaluateObjective(double const* const* parameters, double* objective,
                         double** gradients) const override;

 private:
  template <typename S>
  bool EvaluateAs(double const* const* parameters, double* objective, double** gradients) const;

  const LanguageViewTargets& view_;
  SuperGPairs pairs_;
  LanguageFieldShape shape_;
  const double* position_;
  bool double_precision_;
};

// Fits the language field to given per-SuperG unit features a_j (an initialisation, e.g. the
// averaged targets): L = 1/S' sum_j (1 - l̂_j . a_j) over the S' SuperGs with a non-zero a_j,
// over the same tensors as LanguageCosineCost.
class LanguageFeatureFitCost : public ScalarObjectiveCost {
 public:
  // `features` (S x D) and `position` must outlive the cost.
  LanguageFeatureFitCost(const RowMatrix<double>& features, const LanguageFieldShape& shape,
                         const double* position);

 protected:
  bool EvaluateObjective(double const* const* parameters, double* objective,
                         double** gradients) const override;

 private:
  const RowMatrix<double>& features_;
  LanguageFieldShape shape_;
  const double* position_;
  int fitted_ = 0;
};

}  // namespace sg
