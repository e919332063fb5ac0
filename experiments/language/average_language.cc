#include "experiments/language/average_language.h"

#include "core/error.h"
#include "core/model/language_field.h"
#include "losses/costs/language_cost.h"

namespace sg {

RowMatrix<double> ProjectTargets(const LanguageProblem& problem) {
  if (problem.views.empty()) throw Error("stage 3", "no training view has supervised pixels");
  RowMatrix<double> F = RowMatrix<double>::Zero(problem.num_superg, problem.feature_dim);
  // W_vᵀ T_v = C_v targets_v, with C_v (S x masks) the weight each SuperG has under each mask:
  // the 512 columns are touched once per (SuperG, mask) pair instead of once per pixel entry.
  for (const LanguageViewTargets& v : problem.views) {
    const SuperGWeights& w = v.weights;
    RowMatrix<double> C = RowMatrix<double>::Zero(problem.num_superg, v.targets.rows());
    for (int r = 0; r < w.rows(); ++r)
      for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k)
        C(w.superg[k], v.target_of_row[r]) += w.weight[k];
    F.noalias() += C * v.targets.cast<double>();
  }
  return F;
}

void NormaliseRows(RowMatrix<double>* features) {
  for (Eigen::Index j = 0; j < features->rows(); ++j) {
    const double n = features->row(j).norm();
    if (n > 0) features->row(j) /= n;
  }
}

RowMatrix<double> AverageFeatures(const LanguageProblem& problem) {
  RowMatrix<double> F = ProjectTargets(problem);
  NormaliseRows(&F);
  return F;
}

double StoreFeatures(const LanguageProblem& problem, const RowMatrix<double>& F,
                     ParameterStore* out) {
  out->Add(LanguageField::kFeatures, static_cast<int>(F.rows()), static_cast<int>(F.cols()),
           std::vector<double>(F.data(), F.data() + F.size()));
  double loss = 0;
  for (const LanguageViewTargets& v : problem.views) loss += LanguageCosineCost::Loss(v, F);
  return loss / problem.views.size();
}

double AverageLanguage::Fit(const LanguageProblem& problem, ParameterStore* out) {
  return StoreFeatures(problem, AverageFeatures(problem), out);
}

}  // namespace sg
