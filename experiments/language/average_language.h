// `stage3.method: average`: each SuperG's feature is the visibility-weighted mean of the CLIP
// targets it is blended into, l̂_j = normalise(sum_views sum_r W_rj t_r), with no training. It is
// the registration method's regularisation target L̂_0 and its lambda -> infinity limit, and a
// baseline for the learned field. SuperGs no supervised pixel sees get a zero feature (they
// match no query).
#pragma once

#include "experiments/language/language_method.h"

namespace sg {

// The targets projected onto the SuperGs, sum_views W_vᵀ T_v (S x D, not normalised): the
// average's numerator and the registration's right-hand side.
RowMatrix<double> ProjectTargets(const LanguageProblem& problem);

// The averaged features (S x D; zero rows for SuperGs no supervised pixel sees).
RowMatrix<double> AverageFeatures(const LanguageProblem& problem);

// Scales every non-zero row to unit length.
void NormaliseRows(RowMatrix<double>* features);

// Writes F as LanguageField::kFeatures and returns its mean cosine loss over the training views:
// the output of the methods that produce features directly.
double StoreFeatures(const LanguageProblem& problem, const RowMatrix<double>& features,
                     ParameterStore* out);

class AverageLanguage : public LanguageMethod {
 public:
  double Fit(const LanguageProblem& problem, ParameterStore* out) override;
};

}  // namespace sg
