#include "rasterizer/huge_pages.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <numeric>

namespace sg::raster {
namespace {

TEST(HugePageAllocator, LargeArraysAreAlignedToHugePagesAndHoldTheirValues) {
  constexpr size_t kHuge = huge_pages::kHugePage;
  HugeVector<float> v(3 * kHuge / sizeof(float) + 5);  // not a whole number of huge pages
  EXPECT_EQ(reinterpret_cast<uintptr_t>(v.data()) % kHuge, 0u);
  std::iota(v.begin(), v.end(), 0.0f);
  EXPECT_EQ(v.back(), static_cast<float>(v.size() - 1));
  EXPECT_EQ(v.front(), 0.0f);
}

TEST(HugePageAllocator, GrowingMovesTheValuesAcrossBothKindsOfAllocation) {
  HugeVector<uint32_t> v;
  const uint32_t n = 3 << 20;  // 12 MiB: starts on std::allocator, ends on mappings
  for (uint32_t k = 0; k < n; ++k) v.push_back(k * 7u);
  for (uint32_t k = 0; k < n; k += 4099) ASSERT_EQ(v[k], k * 7u);
  EXPECT_EQ(v[n - 1], (n - 1) * 7u);
  v.resize(10);
  v.shrink_to_fit();  // back below the threshold
  EXPECT_EQ(v[9], 63u);
}

TEST(HugePageAllocator, MappingSizesAreWholeHugePagesInFourClassesPerDoubling) {
  constexpr size_t kHuge = huge_pages::kHugePage;
  EXPECT_EQ(huge_pages::MappingSize(1), kHuge);
  EXPECT_EQ(huge_pages::MappingSize(4 * kHuge), 4 * kHuge);
  EXPECT_EQ(huge_pages::MappingSize(4 * kHuge + 1), 5 * kHuge);
  EXPECT_EQ(huge_pages::MappingSize(8 * kHuge + 1), 10 * kHuge);
  EXPECT_EQ(huge_pages::MappingSize(17 * kHuge), 20 * kHuge);
  for (size_t bytes = 1; bytes < (size_t{1} << 34); bytes = bytes * 3 + 7) {
    const size_t size = huge_pages::MappingSize(bytes);
    EXPECT_GE(size, bytes);
    EXPECT_EQ(size % kHuge, 0u);
    EXPECT_LE(size, std::max(kHuge, bytes + bytes / 4 + kHuge)) << bytes;
  }
}

// A freed mapping goes to the next array of its size class instead of a fresh mapping.
TEST(HugePageAllocator, FreedMappingsAreReused) {
  const size_t n = 9 * huge_pages::kHugePage / sizeof(float);  // class of 10 huge pages
  const float* first = nullptr;
  {
    HugeVector<float> v(n, 1.0f);
    first = v.data();
  }
  HugeVector<float> w(n + n / 20, 2.0f);  // same class
  EXPECT_EQ(w.data(), first);
  EXPECT_EQ(w.back(), 2.0f);
}

}  // namespace
}  // namespace sg::raster
