// Parallel passes over a batch of anchors whose results do not depend on the threads: the batch is
// cut into contiguous groups whose number depends only on the batch size and on the size of the
// per-group accumulators, every group sums into its own partial (serially, in anchor order), and
// the partials are added in group order. One thread or many give the same bits.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "core/model/mlp.h"

namespace sg {

class AnchorGroups {
 public:
  // Groups of at least 512 anchors, at most 16 of them, and (down to 4) few enough that their
  // partials of `partial_size` values each stay within 2^24 values in all.
  AnchorGroups(int anchors, int64_t partial_size);
  int size() const { return count_; }
  int begin(int g) const { return static_cast<int>(int64_t(anchors_) * g / count_); }
  int end(int g) const { return begin(g + 1); }

  // f(group, begin, end) for every group, in parallel.
  void ParallelFor(const std::function<void(int group, int begin, int end)>& f) const;

 private:
  int anchors_, count_;
};

// One rows x cols partial per group, in buffers that outlive a pass (and the call), so that
// repeated passes neither allocate nor fault their pages in again.
template <typename S>
class GroupPartials {
 public:
  using Map = Eigen::Map<RowMatrix<S>>;
  // Sizes the partials of `groups` groups; each group zeroes its own with Zeroed.
  void Resize(int groups, int rows, int cols) {
    buffers_.resize(size_t(groups));
    rows_ = rows;
    cols_ = cols;
  }
  Map Zeroed(int g) {
    buffers_[g].assign(size_t(rows_) * cols_, S(0));
    return Map(buffers_[g].data(), rows_, cols_);
  }

  // out = partial 0 + partial 1 + ... in that order for every entry (in parallel over entries).
  void Sum(RowMatrix<S>* out) const;

 private:
  std::vector<std::vector<S>> buffers_;
  int rows_ = 0, cols_ = 0;
};

}  // namespace sg
