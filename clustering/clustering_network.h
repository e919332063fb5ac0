// The learned SuperG clustering network of the paper (section 3.3, after SPNet). Anchors i carry
// e_i in {x_i, f^g_i, f^s_i}; SuperGs j carry centres ê_j. Each anchor is associated with its k
// nearest SuperGs N_i (fixed at initialisation):
//   a_ij = F_sg([F_phi(x_i - x̂_j), F_varphi(f^s_i - f̂^s_j), F_psi(f^g_i - f̂^g_j)]),
//   A_ij = softmax over j in N_i,
// and the centres are refined T times (paper eq. 4):
//   ê_j <- sum_{i: j in N_i} A_ij e_i / sum_{i: j in N_i} A_ij,
// with A recomputed from the new centres each time. An encoder switched off passes its difference
// through unchanged (the appendix's component ablation; with none, F_sg sees the raw differences).
// Every encoder and F_sg is a one-hidden-layer ReLU MLP (core/model/mlp.h) whose four tensors live
// in the parameter store as "clustering.<name>.*".
// Forward and Backward run over chunks of anchors in parallel, on the weights rearranged into an
// equivalent form that needs less arithmetic per candidate (clustering_network.cc); sums over
// anchors are taken per fixed anchor group and added in group order (anchor_groups.h), so the
// results do not depend on the number of threads.
#pragma once

#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "clustering/anchor_groups.h"
#include "clustering/clustering_method.h"
#include "core/model/mlp.h"
#include "core/optim/parameter_store.h"

namespace sg {

struct ClusteringNetworkOptions {
  int k = 3;         // candidate SuperGs per anchor
  int unrolled = 4;  // T
  int hidden = 32;   // hidden and output width of every encoder, hidden width of F_sg
  bool use_f_phi = true, use_f_varphi = true, use_f_psi = true;
};

// The fixed data of one clustering: standardised anchor features, the initial centres (farthest
// point sampling of S anchors, then the mean features of each one's Voronoi cell) and the k nearest
// initial centres of every anchor.
struct ClusteringData {
  RowMatrix<double> x, g, s;     // N x 3, N x Dg, N x Ds (Ds may be 0)
  RowMatrix<double> x0, g0, s0;  // S x ..., the initial centres
  std::vector<int> candidates;   // N x k SuperG indices, nearest first
  int k = 0;
  int anchors() const { return static_cast<int>(x.rows()); }
  int superg() const { return static_cast<int>(x0.rows()); }
  // The features stacked in encoder order, [x | f^s | f^g], as the network's centres are kept.
  int stacked_dim() const { return static_cast<int>(3 + s.cols() + g.cols()); }
  int s_column() const { return 3; }
  int g_column() const { return static_cast<int>(3 + s.cols()); }
};

// Each block scaled to unit RMS row norm, positions by their RMS distance to the mean, so that the
// reconstruction terms weigh the three alike whatever the scene's units. S is clamped to N.
ClusteringData PrepareClusteringData(const AnchorFeatures& anchors, int num_superg, int k);

// Indices of `count` points chosen by farthest point sampling from point 0.
std::vector<int> FarthestPointSample(const RowMatrix<double>& points, int count);

class ClusteringNetwork {
 public:
  enum Encoder { kPhi, kVarphi, kPsi, kNumEncoders };  // position, segmentation, geometry

  ClusteringNetwork(const ClusteringNetworkOptions& options, int geometry_dim,
                    int segmentation_dim);

  // Adds the tensors of the enabled MLPs (torch.nn.Linear initialisation).
  void AddTensors(ParameterStore* store, std::mt19937_64& rng) const;
  // Their names in block order: the enabled encoders' four each (phi, varphi, psi), then F_sg's;
  // and the number of values of each.
  std::vector<std::string> TensorNames() const;
  std::vector<int32_t> BlockSizes() const;
  const ClusteringNetworkOptions& options() const { return options_; }
  bool enabled(Encoder e) const;
  int dim(Encoder e) const { return dims_[e]; }  // the encoder's input size

  // The unrolled forward over anchors `batch` (all anchors when empty): ê^(t) for t = 0..T
  // (ê^(0) are the initial centres; centres no batch anchor points to keep theirs) and A^(T).
  template <typename S>
  struct Trace {
    std::vector<RowMatrix<S>> centres;   // per t: S x stacked_dim, columns [x̂ | f̂^s | f̂^g]
    std::vector<std::vector<S>> weight;  // per t < T: sum of A^(t)_ij over i, ê^(t+1)'s denominator
    std::vector<S> A;                    // A^(T), |batch| x k
    RowMatrix<S> projected;              // |batch| x (first layers * hidden): e_i W of each
    GroupPartials<S> partials;           // scratch of the passes, reused by later evaluations
  };
  template <typename S>
  void Forward(const ClusteringData& data, const std::vector<int>& batch,
               const double* const* parameters, Trace<S>* trace) const;

  // Backward through the T refinements of `trace` (whose scratch it uses), given dL/dA^(T)
  // (|batch| x k) and dL/dê^(T) (S x stacked_dim); writes the gradient of every block
  // (TensorNames order, overwritten) that is non-null. Recomputes the associations rather than
  // keeping them, so memory stays O(N).
  template <typename S>
  void Backward(const ClusteringData& data, const std::vector<int>& batch,
                const double* const* parameters, Trace<S>* trace, const std::vector<S>& dA,
                const RowMatrix<S>& d_centres, double** gradients) const;

  // A trace to fill, and back when done: finished traces are reused by later evaluations (one per
  // concurrent evaluation), so that their large buffers are not allocated and faulted in anew.
  template <typename S>
  std::unique_ptr<Trace<S>> TakeTrace() const;
  template <typename S>
  void ReturnTrace(std::unique_ptr<Trace<S>> trace) const;

  // Hard assignment: each anchor to its candidate of largest A^(T), over all anchors; with A^(T)
  // itself as the assignment's association.
  SuperGAssignment Assign(const ClusteringData& data, const double* const* parameters) const;

 private:
  std::vector<MlpShape> Shapes() const;  // per MLP, in block order

  ClusteringNetworkOptions options_;
  int dims_[kNumEncoders];  // input size of each encoder: 3, Ds, Dg
  mutable std::mutex traces_mutex_;
  mutable std::vector<std::unique_ptr<Trace<float>>> float_traces_;
  mutable std::vector<std::unique_ptr<Trace<double>>> double_traces_;
};

}  // namespace sg
