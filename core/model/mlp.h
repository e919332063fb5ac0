// The small decoders of the paper and Scaffold-GS: one hidden layer with ReLU,
//   y = W2ᵀ relu(W1ᵀ x + b1) + b2,
// evaluated over a batch of rows, with the analytic backward. The weights are store tensors
// "<name>.w1" (in x hidden), "<name>.b1" (1 x hidden), "<name>.w2" (hidden x out) and "<name>.b2"
// (1 x out), so each weight matrix and bias is its own Ceres parameter block. Output activations
// (tanh, sigmoid, ...) belong to the caller, which knows what each output means.
#pragma once

#include <Eigen/Core>
#include <array>
#include <random>
#include <string>

#include "core/optim/parameter_store.h"

namespace sg {

template <typename S>
using RowMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct MlpShape {
  int in = 0, hidden = 0, out = 0;
};

// A store tensor as a float matrix (the float paths' copy of double parameters).
RowMatrix<float> TensorAsFloat(const TensorView& tensor);

// Names of the four tensors of MLP `name`, in block order.
std::array<std::string, 4> MlpTensorNames(const std::string& name);

// Adds the four tensors with torch.nn.Linear's default initialisation (weights and biases uniform
// in +-1/sqrt(fan_in)), which Scaffold-GS's decoders start from.
void AddMlp(ParameterStore* store, const std::string& name, const MlpShape& shape,
            std::mt19937_64& rng);

// The shape of MLP `name` in the store; an error naming the tensor if the four are inconsistent.
MlpShape ReadMlpShape(const ParameterStore& store, const std::string& name);

// Weights copied to scalar S, from four double arrays laid out as the store tensors.
template <typename S>
struct MlpWeights {
  RowMatrix<S> w1, w2;
  Eigen::Matrix<S, 1, Eigen::Dynamic> b1, b2;

  MlpWeights() = default;
  MlpWeights(const MlpShape& shape, const double* const* tensors);  // w1, b1, w2, b2
  MlpShape shape() const {
    return {static_cast<int>(w1.rows()), static_cast<int>(w1.cols()), static_cast<int>(w2.cols())};
  }

  // y = relu(x W1 + b1) W2 + b2 for rows x (n x in); keeps the hidden activations for Backward.
  void Forward(const RowMatrix<S>& x, RowMatrix<S>* y, RowMatrix<S>* hidden) const;
};

// Gradients of one MLP, laid out as its store tensors.
template <typename S>
struct MlpGradients {
  RowMatrix<S> w1, w2;
  Eigen::Matrix<S, 1, Eigen::Dynamic> b1, b2;
};

// From dL/dy (n x out) and the forward's x and hidden activations: the weight gradients and,
// when dx is non-null, dL/dx (n x in).
template <typename S>
void MlpBackward(const MlpWeights<S>& weights, const RowMatrix<S>& x, const RowMatrix<S>& hidden,
                 const RowMatrix<S>& dy, MlpGradients<S>* grads, RowMatrix<S>* dx);

}  // namespace sg
