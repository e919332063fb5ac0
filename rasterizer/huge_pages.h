// Large arrays on transparent huge pages. The rasterizer reads its per-Gaussian and per-pair
// arrays (megabytes each) in scattered order; with 4 KiB pages those reads miss the TLB as often
// as the cache. Linux backs an anonymous mapping with 2 MiB pages when asked by madvise (policy
// "madvise" or "always" in /sys/kernel/mm/transparent_hugepage/enabled), so the big arrays ask.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <new>
#include <vector>

namespace sg::raster {

namespace huge_pages {

constexpr size_t kHugePage = size_t{2} << 20;
constexpr size_t kMinBytes = size_t{256} << 10;  // smaller arrays stay with std::allocator

// Mapping sizes are whole huge pages in classes of four per doubling (at most 25% over, and
// only in address space: pages never touched take no memory), so that arrays of similar sizes,
// such as the per-pair arrays of different views, share freed mappings.
inline size_t MappingSize(size_t bytes) {
  size_t pages = (bytes + kHugePage - 1) / kHugePage;
  if (pages > 4) {
    const int k = 63 - __builtin_clzll(pages);  // pages in [2^k, 2^(k+1))
    const size_t step = size_t{1} << (k - 2);
    pages = (pages + step - 1) / step * step;
  }
  return pages * kHugePage;
}

// Freed mappings kept for reuse, up to kMaxBytes (the oldest are unmapped first): training
// allocates the same arrays every step, and a fresh mapping is faulted in and zeroed each time.
class MappingCache {
 public:
  static MappingCache& Get() {
    static MappingCache* cache = new MappingCache;  // never destroyed: arrays may outlive statics
    return *cache;
  }
  void* Take(size_t size) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (size_t k = free_.size(); k-- > 0;)
      if (free_[k].size == size) {
        void* p = free_[k].address;
        free_.erase(free_.begin() + static_cast<std::ptrdiff_t>(k));
        bytes_ -= size;
        return p;
      }
    return nullptr;
  }
  void Give(void* p, size_t size) {
    if (size > kMaxBytes) {
      munmap(p, size);
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back({p, size});
    bytes_ += size;
    while (bytes_ > kMaxBytes) {
      munmap(free_.front().address, free_.front().size);
      bytes_ -= free_.front().size;
      free_.erase(free_.begin());
    }
  }

 private:
  static constexpr size_t kMaxBytes = size_t{512} << 20;
  struct Mapping {
    void* address;
    size_t size;
  };
  std::mutex mutex_;
  std::vector<Mapping> free_;
  size_t bytes_ = 0;
};

// A private anonymous mapping of `size` bytes aligned to a huge page, with MADV_HUGEPAGE asked
// before any page is touched (so the first faults already get huge pages). Where the kernel
// refuses (THP off), the mapping stays on small pages.
inline void* Map(size_t size) {
  if (void* p = MappingCache::Get().Take(size)) return p;
  // Over-map by one huge page and trim both ends, so that the kept range is aligned.
  void* raw =
      mmap(nullptr, size + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const uintptr_t begin = reinterpret_cast<uintptr_t>(raw);
  const uintptr_t aligned = (begin + kHugePage - 1) & ~(kHugePage - 1);
  if (aligned > begin) munmap(raw, aligned - begin);
  if (const size_t tail = begin + kHugePage - aligned; tail > 0)
    munmap(reinterpret_cast<void*>(aligned + size), tail);
  madvise(reinterpret_cast<void*>(aligned), size, MADV_HUGEPAGE);
  return reinterpret_cast<void*>(aligned);
}

}  // namespace huge_pages

// std::allocator below huge_pages::kMinBytes, huge-page mappings above.
template <typename T>
struct HugePageAllocator {
  using value_type = T;

  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) {}

  T* allocate(size_t n) {
    const size_t bytes = n * sizeof(T);
    if (bytes < huge_pages::kMinBytes) return std::allocator<T>().allocate(n);
    return static_cast<T*>(huge_pages::Map(huge_pages::MappingSize(bytes)));
  }
  void deallocate(T* p, size_t n) {
    const size_t bytes = n * sizeof(T);
    if (bytes < huge_pages::kMinBytes) return std::allocator<T>().deallocate(p, n);
    huge_pages::MappingCache::Get().Give(p, huge_pages::MappingSize(bytes));
  }

  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const {
    return true;
  }
  template <typename U>
  bool operator!=(const HugePageAllocator<U>&) const {
    return false;
  }
};

template <typename T>
using HugeVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace sg::raster
