#include "experiments/language/registration_language.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>

#include "core/error.h"
#include "experiments/language/average_language.h"

namespace sg {
namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The lower triangle of A = sum_v W_vᵀ W_v, column-major (column j holds rows k >= j). Each
// view's weights are transposed once (pixels per SuperG); column j then gathers, over the pixels
// that see SuperG j, their entries k >= j into a dense accumulator. Work is sum_r nnz_r² and
// memory linear in the entries; columns run in parallel and each sums its views in order, so
// the result does not depend on the thread count.
Eigen::SparseMatrix<double> LowerGram(const LanguageProblem& problem) {
  const int S = problem.num_superg;
  struct Transposed {
    std::vector<uint32_t> offsets;  // S + 1
    std::vector<int32_t> rows;
    std::vector<float> weights;
  };
  std::vector<Transposed> by_superg(problem.views.size());
  for (size_t v = 0; v < problem.views.size(); ++v) {
    const SuperGWeights& w = problem.views[v].weights;
    if (w.num_superg != S) throw Error("stage 3", "view weights do not match the SuperG count");
    Transposed& t = by_superg[v];
    t.offsets.assign(S + 1, 0);
    for (int32_t j : w.superg) ++t.offsets[j + 1];
    for (int j = 0; j < S; ++j) t.offsets[j + 1] += t.offsets[j];
    t.rows.resize(w.entries());
    t.weights.resize(w.entries());
    std::vector<uint32_t> fill(t.offsets.begin(), t.offsets.end() - 1);
    for (int r = 0; r < w.rows(); ++r)
      for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k) {
        const uint32_t at = fill[w.superg[k]]++;
        t.rows[at] = r;
        t.weights[at] = w.weight[k];
      }
  }
  std::vector<std::vector<std::pair<int, double>>> columns(S);
  struct Scratch {
    std::vector<double> sum;
    std::vector<char> seen;
    std::vector<int> touched;
  };
  tbb::enumerable_thread_specific<Scratch> scratch([S] {
    return Scratch{std::vector<double>(S, 0.0), std::vector<char>(S, 0), {}};
  });
  tbb::parallel_for(0, S, [&](int j) {
    Scratch& sc = scratch.local();
    sc.touched.push_back(j);  // the diagonal is always stored, for the prior added to it
    sc.seen[j] = 1;
    for (size_t v = 0; v < problem.views.size(); ++v) {
      const SuperGWeights& w = problem.views[v].weights;
      const Transposed& t = by_superg[v];
      for (uint32_t e = t.offsets[j]; e < t.offsets[j + 1]; ++e) {
        const int r = t.rows[e];
        const double wj = t.weights[e];
        for (uint32_t k = w.offsets[r]; k < w.offsets[r + 1]; ++k) {
          const int32_t col = w.superg[k];
          if (col < j) continue;
          if (!sc.seen[col]) {
            sc.seen[col] = 1;
            sc.touched.push_back(col);
          }
          sc.sum[col] += wj * w.weight[k];
        }
      }
    }
    std::sort(sc.touched.begin(), sc.touched.end());
    std::vector<std::pair<int, double>>& out = columns[j];
    out.reserve(sc.touched.size());
    for (int k : sc.touched) {
      out.emplace_back(k, sc.sum[k]);
      sc.sum[k] = 0.0;
      sc.seen[k] = 0;
    }
    sc.touched.clear();
  });
  Eigen::SparseMatrix<double> A(S, S);
  size_t nnz = 0;
  for (const auto& c : columns) nnz += c.size();
  A.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  Eigen::Index at = 0;
  for (int j = 0; j < S; ++j) {
    A.outerIndexPtr()[j] = static_cast<int>(at);
    for (const auto& [k, value] : columns[j]) {
      A.innerIndexPtr()[at] = k;
      A.valuePtr()[at++] = value;
    }
  }
  A.outerIndexPtr()[S] = static_cast<int>(at);
  return A;
}

}  // namespace

double RegistrationLambda(const Config& config) {
  const double lambda = config.GetDouble("stage3.registration_lambda");
  if (!(lambda > 0))
    throw Error("stage3.registration_lambda",
                "must be > 0: without the prior the normal equations are singular for SuperGs no "
                "pixel sees");
  return lambda;
}

RowMatrix<double> RegisterFeatures(const LanguageProblem& problem, double lambda,
                                   RegistrationStats* stats) {
  RegistrationStats local;
  RegistrationStats& st = stats ? *stats : local;
  st = RegistrationStats();
  const int S = problem.num_superg;
  auto t = std::chrono::steady_clock::now();
  for (const LanguageViewTargets& v : problem.views) st.supervised_pixels += v.weights.rows();
  if (st.supervised_pixels == 0) throw Error("stage 3", "no training view has supervised pixels");
  // Everything scaled by 1/N: (A/N + lambda I) L = WᵀT/N + lambda L̂_0.
  const double n = static_cast<double>(st.supervised_pixels);
  Eigen::SparseMatrix<double> A = LowerGram(problem);
  A /= n;
  for (int j = 0; j < S; ++j)
    A.valuePtr()[A.outerIndexPtr()[j]] += lambda;  // the diagonal leads each column
  const RowMatrix<double> projected = ProjectTargets(problem);
  RowMatrix<double> average = projected;
  NormaliseRows(&average);
  const Eigen::MatrixXd rhs = projected / n + lambda * average;
  st.gram_nonzeros = A.nonZeros();
  st.assemble_seconds = Since(t);

  t = std::chrono::steady_clock::now();
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> cholesky;
  cholesky.compute(A);
  if (cholesky.info() != Eigen::Success)
    throw Error("stage 3 registration",
                "CHOLMOD could not factor the normal equations (not positive definite)");
  st.factor_nonzeros = cholesky.cholmod().lnz;
  st.factor_seconds = Since(t);

  t = std::chrono::steady_clock::now();
  const Eigen::MatrixXd solution = cholesky.solve(rhs);
  if (cholesky.info() != Eigen::Success || !solution.allFinite())
    throw Error("stage 3 registration", "the CHOLMOD solve failed");
  RowMatrix<double> F = solution;
  NormaliseRows(&F);
  st.solve_seconds = Since(t);
  size_t entries = 0;
  for (const LanguageViewTargets& v : problem.views) entries += v.weights.entries();
  st.bytes = 8.0 * double(entries) + 12.0 * double(st.gram_nonzeros) + 12.0 * st.factor_nonzeros +
             3.0 * 8.0 * double(rhs.size());
  return F;
}

RegistrationLanguage::RegistrationLanguage(const Config& config)
    : lambda_(RegistrationLambda(config)) {}

double RegistrationLanguage::Fit(const LanguageProblem& problem, ParameterStore* out) {
  return StoreFeatures(problem, RegisterFeatures(problem, lambda_, &stats_), out);
}

std::vector<std::pair<std::string, double>> RegistrationLanguage::Diagnostics() const {
  return {{"lambda", lambda_},
          {"gram_nonzeros", double(stats_.gram_nonzeros)},
          {"factor_nonzeros", stats_.factor_nonzeros},
          {"assemble_seconds", stats_.assemble_seconds},
          {"factor_seconds", stats_.factor_seconds},
          {"solve_seconds", stats_.solve_seconds},
          {"solver_mb", stats_.bytes / 1e6}};
}

}  // namespace sg
