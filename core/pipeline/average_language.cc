#include "core/pipeline/average_language.h"

#include "core/error.h"
#include "core/model/language_field.h"
#include "losses/language_cost.h"

namespace sg {

RowMatrix<double> AverageFeatures(const LanguageProblem& problem) {
  if (problem.views.empty()) throw Error("stage 3", "no training view has supervised pixels");
  RowMatrix<double> F = RowMatrix<double>::Zero(problem.num_superg, problem.feature_dim);
  for (const LanguageViewTargets& v : problem.views) {
    const SuperGWeights& w = v.weights;
    for (int r = 0; r < w.rows(); ++r)
      for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k)
        F.row(w.superg[k]) += double(w.weight[k]) * v.targets.row(v.target_of_row[r]).cast<double>();
  }
  for (Eigen::Index j = 0; j < F.rows(); ++j) {
    const double n = F.row(j).norm();
    if (n > 0) F.row(j) /= n;
  }
  return F;
}

double AverageLanguage::Fit(const LanguageProblem& problem, ParameterStore* out) {
  const RowMatrix<double> F = AverageFeatures(problem);
  out->Add(LanguageField::kFeatures, static_cast<int>(F.rows()), static_cast<int>(F.cols()),
           std::vector<double>(F.data(), F.data() + F.size()));
  double loss = 0;
  for (const LanguageViewTargets& v : problem.views) loss += LanguageCosineCost::Loss(v, F);
  return loss / problem.views.size();
}

}  // namespace sg
