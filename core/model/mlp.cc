#include "core/model/mlp.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace sg {

RowMatrix<float> TensorAsFloat(const TensorView& t) {
  RowMatrix<float> m(t.rows, t.cols);
  for (int64_t k = 0; k < t.size(); ++k) m.data()[k] = static_cast<float>(t.data[k]);
  return m;
}

std::array<std::string, 4> MlpTensorNames(const std::string& name) {
  return {name + ".w1", name + ".b1", name + ".w2", name + ".b2"};
}

void AddMlp(ParameterStore* store, const std::string& name, const MlpShape& shape,
            std::mt19937_64& rng) {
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

namespace {

// Batches are cut into fixed row blocks that run in parallel; weight gradients are summed over
// the blocks in block order, so results do not depend on the number of threads.
constexpr Eigen::Index kRowBlock = 2048;

Eigen::Index Blocks(Eigen::Index rows) { return (rows + kRowBlock - 1) / kRowBlock; }

template <typename F>
void ForEachBlock(Eigen::Index rows, F&& f) {
  tbb::parallel_for(Eigen::Index{0}, Blocks(rows), [&](Eigen::Index b) {
    const Eigen::Index begin = b * kRowBlock;
    f(b, begin, std::min(rows, begin + kRowBlock) - begin);
  });
}

}  // namespace

template <typename S>
void MlpWeights<S>::Forward(const RowMatrix<S>& x, RowMatrix<S>* y, RowMatrix<S>* hidden) const {
  hidden->resize(x.rows(), w1.cols());
  y->resize(x.rows(), w2.cols());
  ForEachBlock(x.rows(), [&](Eigen::Index, Eigen::Index begin, Eigen::Index n) {
    auto h = hidden->middleRows(begin, n);
    h.noalias() = x.middleRows(begin, n) * w1;
    h = (h.rowwise() + b1).cwiseMax(S(0));
    auto out = y->middleRows(begin, n);
    out.noalias() = h * w2;
    out.rowwise() += b2;
  });
}

template <typename S>
void MlpBackward(const MlpWeights<S>& w, const RowMatrix<S>& x, const RowMatrix<S>& hidden,
                 const RowMatrix<S>& dy, MlpGradients<S>* g, RowMatrix<S>* dx) {
  const Eigen::Index rows = x.rows(), blocks = Blocks(rows);
  std::vector<MlpGradients<S>> partial(static_cast<size_t>(blocks));
  if (dx) dx->resize(rows, w.w1.rows());
  ForEachBlock(rows, [&](Eigen::Index b, Eigen::Index begin, Eigen::Index n) {
    MlpGradients<S>& p = partial[b];
    const auto h = hidden.middleRows(begin, n);
    const auto d = dy.middleRows(begin, n);
    p.w2.noalias() = h.transpose() * d;
    p.b2 = d.colwise().sum();
    // ReLU passes the gradient where the unit was active (hidden > 0), as torch's ReLU backward.
    const RowMatrix<S> d_hidden =
        ((d * w.w2.transpose()).array() * (h.array() > S(0)).template cast<S>()).matrix();
    p.w1.noalias() = x.middleRows(begin, n).transpose() * d_hidden;
    p.b1 = d_hidden.colwise().sum();
    if (dx) dx->middleRows(begin, n).noalias() = d_hidden * w.w1.transpose();
  });
  g->w1 = RowMatrix<S>::Zero(w.w1.rows(), w.w1.cols());
  g->w2 = RowMatrix<S>::Zero(w.w2.rows(), w.w2.cols());
  g->b1 = Eigen::Matrix<S, 1, Eigen::Dynamic>::Zero(w.b1.size());
  g->b2 = Eigen::Matrix<S, 1, Eigen::Dynamic>::Zero(w.b2.size());
  for (const MlpGradients<S>& p : partial) {
    g->w1 += p.w1;
    g->w2 += p.w2;
    g->b1 += p.b1;
    g->b2 += p.b2;
  }
}

template struct MlpWeights<float>;
template struct MlpWeights<double>;
template void MlpBackward(const MlpWeights<float>&, const RowMatrix<float>&,
                          const RowMatrix<float>&, const RowMatrix<float>&, MlpGradients<float>*,
                          RowMatrix<float>*);
template void MlpBackward(const MlpWeights<double>&, const RowMatrix<double>&,
                          const RowMatrix<double>&, const RowMatrix<double>&, MlpGradients<double>*,
                          RowMatrix<double>*);

}  // namespace sg
