#include "clustering/anchor_groups.h"

#include <tbb/parallel_for.h>

#include <algorithm>

namespace sg {

AnchorGroups::AnchorGroups(int anchors, int64_t partial_size) : anchors_(anchors) {
  constexpr int kMinAnchors = 512, kMaxGroups = 16;
  constexpr int64_t kPartialBudget = int64_t(1) << 24;
  int64_t count = std::min<int64_t>(kMaxGroups, (anchors + kMinAnchors - 1) / kMinAnchors);
  // Very many centres lower the count, but never below 4 (still parallel on a few cores).
  count =
      std::min(count, std::max<int64_t>(4, kPartialBudget / std::max<int64_t>(partial_size, 1)));
  count_ = static_cast<int>(std::max<int64_t>(count, 1));
}

void AnchorGroups::ParallelFor(const std::function<void(int, int, int)>& f) const {
  tbb::parallel_for(0, count_, [&](int g) { f(g, begin(g), end(g)); });
}

template <typename S>
void GroupPartials<S>::Sum(RowMatrix<S>* out) const {
  out->resize(rows_, cols_);
  const int64_t size = int64_t(rows_) * cols_, block = 1 << 14;
  tbb::parallel_for(int64_t{0}, (size + block - 1) / block, [&](int64_t b) {
    const int64_t begin = b * block, end = std::min(size, begin + block);
    S* o = out->data();
    std::copy(buffers_[0].begin() + begin, buffers_[0].begin() + end, o + begin);
    for (size_t g = 1; g < buffers_.size(); ++g)
      for (int64_t e = begin; e < end; ++e) o[e] += buffers_[g][e];
  });
}

template class GroupPartials<float>;
template class GroupPartials<double>;

}  // namespace sg
