// Learnable state: named, contiguous, row-major double tensors (rows x cols), one per attribute
// ("means" N x 3, "mlp_opacity.w1" 35 x 32). Each tensor is one Ceres parameter block: its data
// pointer and rows * cols doubles.
//
// Pointers stay fixed except through KeepRows and AppendRows (pruning and densification), which
// reallocate the tensor and its companions. Those, and Add, bump layout_version(); a ceres::Problem
// built over the old pointers must then be rebuilt (StochasticDriver::Rebuild).
//
// Companions are row-aligned arrays that travel with a tensor through KeepRows/AppendRows: Adam's
// moments, densification statistics. Kept rows carry their values over and appended rows start at
// zero, as 3DGS's densification treats its optimiser state.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace sg {

// A view of one tensor; valid until the next KeepRows/AppendRows of that tensor.
struct TensorView {
  double* data = nullptr;
  int rows = 0;
  int cols = 0;
  int64_t size() const { return static_cast<int64_t>(rows) * cols; }
  double& at(int row, int col) const { return data[static_cast<int64_t>(row) * cols + col]; }
};

class ParameterStore {
 public:
  ParameterStore() = default;
  ParameterStore(const ParameterStore&) = delete;
  ParameterStore& operator=(const ParameterStore&) = delete;

  // Adds a tensor holding `values` (rows * cols, row-major), zeros, or `fill` (a separate name,
  // so that a one-element list {v} cannot silently mean a fill). Returns its index; indices are
  // dense, in order of addition, and never change. Duplicate names, an empty name, negative sizes
  // or a wrong number of values are errors.
  int Add(const std::string& name, int rows, int cols, const std::vector<double>& values);
  int Add(const std::string& name, int rows, int cols) { return AddFilled(name, rows, cols, 0.0); }
  int AddFilled(const std::string& name, int rows, int cols, double fill);

  bool Has(const std::string& name) const { return index_.count(name) != 0; }
  int Index(const std::string& name) const;  // unknown names are an error listing the valid ones
  TensorView Get(const std::string& name) const { return Get(Index(name)); }
  TensorView Get(int index) const;
  const std::string& Name(int index) const;
  std::vector<std::string> Names() const;  // in index order
  int NumTensors() const { return static_cast<int>(tensors_.size()); }
  int64_t TotalSize() const;  // doubles over all tensors (companions not counted)

  // Keeps rows kept[0], kept[1], ... in that order (row i of the result is old row kept[i]), and
  // the same rows of every companion. Indices must be in range and distinct (copying a row is
  // AppendRows' job, so that clones start with zero optimiser state). Reallocates.
  void KeepRows(const std::string& name, const std::vector<int>& kept);
  // Appends n rows (n * cols doubles, row-major); companions grow by n zero rows. Reallocates.
  void AppendRows(const std::string& name, const double* values, int n);
  void AppendRows(const std::string& name, const std::vector<double>& values);

  // The companion `key` of a tensor: rows x cols doubles (cols = the tensor's when -1), created
  // zero-filled on first use. Asking again with a different cols is an error.
  double* Companion(int index, const std::string& key, int cols = -1);
  // nullptr when the tensor has no such companion.
  const double* FindCompanion(int index, const std::string& key) const;
  // The keys and column counts of a tensor's companions, in key order (for checkpoints).
  std::vector<std::pair<std::string, int>> Companions(int index) const;

  // Changes whenever a tensor is added or any tensor's (or companion's) storage is reallocated.
  uint64_t layout_version() const { return layout_version_; }

 private:
  struct CompanionArray {
    int cols = 0;
    std::vector<double> values;
  };
  struct Tensor {
    std::string name;
    int rows = 0;
    int cols = 0;
    std::vector<double> values;
    std::map<std::string, CompanionArray> companions;
  };
  Tensor& At(const std::string& name);

  std::vector<std::unique_ptr<Tensor>> tensors_;
  std::map<std::string, int> index_;
  uint64_t layout_version_ = 0;
};

}  // namespace sg
