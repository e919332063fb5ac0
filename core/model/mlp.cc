#include "core/model/mlp.h"

#include <cmath>

#include "core/error.h"

namespace sg {

std::array<std::string, 4> MlpTensorNames(const std::string& name) {
  return {name + ".w1", name + ".b1", name + ".w2", name + ".b2"};
}

void AddMlp(ParameterStore* store, const std::string& name, const MlpShape& shape, std::mt19937_64& rng) {
  if (shape.in <= 0 || shape.hidden <= 0 || shape.out <= 0)
    throw Error(name, "MLP sizes must be positive");
  const auto names = MlpTensorNames(name);
  auto uniform = [&](int rows, int cols, int fan_in) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
    std::uniform_real_distribution<double> u(-bound, bound);
    std::vector<double> v(static_cast<size_t>(rows) * cols);
    for (double& x : v) x = u(rng);
    return v;
  };
  store->Add(names[0], shape.in, shape.hidden, uniform(shape.in, shape.hidden, shape.in));
  store->Add(names[1], 1, shape.hidden, uniform(1, shape.hidden, shape.in));
  store->Add(names[2], shape.hidden, shape.out, uniform(shape.hidden, shape.out, shape.hidden));
  store->Add(names[3], 1, shape.out, uniform(1, shape.out, shape.hidden));
}

MlpShape ReadMlpShape(const ParameterStore& store, const std::string& name) {
  const auto names = MlpTensorNames(name);
  const TensorView w1 = store.Get(names[0]), b1 = store.Get(names[1]), w2 = store.Get(names[2]),
                   b2 = store.Get(names[3]);
  const MlpShape shape{w1.rows, w1.cols, w2.cols};
  if (b1.rows != 1 || b1.cols != shape.hidden || w2.rows != shape.hidden || b2.rows != 1 ||
      b2.cols != shape.out)
    throw Error(name, "inconsistent MLP tensor shapes");
  return shape;
}

template <typename S>
MlpWeights<S>::MlpWeights(const MlpShape& s, const double* const* t)
    : w1(s.in, s.hidden), w2(s.hidden, s.out), b1(s.hidden), b2(s.out) {
  for (int k = 0; k < s.in * s.hidden; ++k) w1.data()[k] = static_cast<S>(t[0][k]);
  for (int k = 0; k < s.hidden; ++k) b1[k] = static_cast<S>(t[1][k]);
  for (int k = 0; k < s.hidden * s.out; ++k) w2.data()[k] = static_cast<S>(t[2][k]);
  for (int k = 0; k < s.out; ++k) b2[k] = static_cast<S>(t[3][k]);
}

template <typename S>
void MlpWeights<S>::Forward(const RowMatrix<S>& x, RowMatrix<S>* y, RowMatrix<S>* hidden) const {
  *hidden = ((x * w1).rowwise() + b1).cwiseMax(S(0));
  *y = (*hidden * w2).rowwise() + b2;
}

template <typename S>
void MlpBackward(const MlpWeights<S>& w, const RowMatrix<S>& x, const RowMatrix<S>& hidden,
                 const RowMatrix<S>& dy, MlpGradients<S>* g, RowMatrix<S>* dx) {
  g->w2.noalias() = hidden.transpose() * dy;
  g->b2 = dy.colwise().sum();
  // ReLU passes the gradient where the unit was active (hidden > 0), as torch's ReLU backward.
  const RowMatrix<S> d_hidden = ((dy * w.w2.transpose()).array() * (hidden.array() > S(0)).template cast<S>()).matrix();
  g->w1.noalias() = x.transpose() * d_hidden;
  g->b1 = d_hidden.colwise().sum();
  if (dx) dx->noalias() = d_hidden * w.w1.transpose();
}

template struct MlpWeights<float>;
template struct MlpWeights<double>;
template void MlpBackward(const MlpWeights<float>&, const RowMatrix<float>&, const RowMatrix<float>&,
                          const RowMatrix<float>&, MlpGradients<float>*, RowMatrix<float>*);
template void MlpBackward(const MlpWeights<double>&, const RowMatrix<double>&, const RowMatrix<double>&,
                          const RowMatrix<double>&, MlpGradients<double>*, RowMatrix<double>*);

}  // namespace sg
