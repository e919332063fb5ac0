// `stage3.method: registration`: training-free SuperG language features, registered in closed
// form onto the frozen pixel-to-SuperG weights W_v of every training view:
//   L̂ = argmin_L  1/N sum_v |W_v L - T_v|² + lambda |L - L̂_0|²,  then rows normalised,
// with T_v the mask-painted CLIP targets, N the supervised pixel count (so lambda does not depend
// on the resolution or the number of views) and L̂_0 the averaged targets of the `average` method
// (its lambda -> infinity limit). The normal equations
//   (A + lambda N I) L = sum_v W_vᵀ T_v + lambda N L̂_0,   A = sum_v W_vᵀ W_v,
// are S x S, sparse (A_jk != 0 only for SuperGs that share a pixel) and positive definite for
// lambda > 0; all 512 columns share one factorisation.
//
// The solve uses CHOLMOD through Eigen's CholmodSupport: it takes the 512 right-hand sides as
// one dense block against a single supernodal factor. Ceres' sparse solvers would see 512 S
// unknowns (the Kronecker product with the identity) and factor a 512x larger system.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "experiments/language/language_method.h"

namespace sg {

struct RegistrationStats {
  long long supervised_pixels = 0;
  long long gram_nonzeros = 0;  // of A (both triangles)
  double factor_nonzeros = 0;   // of the Cholesky factor, as CHOLMOD's analysis counts them
  double assemble_seconds = 0, factor_seconds = 0, solve_seconds = 0;
  double bytes =
      0;  // the transposed weights, A, the factor, and the right-hand side and solution blocks
};

// The registered features (S x D, unit rows; zero for SuperGs no supervised pixel sees).
RowMatrix<double> RegisterFeatures(const LanguageProblem& problem, double lambda,
                                   RegistrationStats* stats = nullptr);

class RegistrationLanguage : public LanguageMethod {
 public:
  explicit RegistrationLanguage(const Config& config);
  double Fit(const LanguageProblem& problem, ParameterStore* out) override;
  std::vector<std::pair<std::string, double>> Diagnostics() const override;

 private:
  double lambda_;
  RegistrationStats stats_;
};

// Checks stage3.registration_lambda for the methods that solve the registration.
double RegistrationLambda(const Config& config);

}  // namespace sg
