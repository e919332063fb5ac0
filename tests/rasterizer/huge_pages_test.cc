#include "rasterizer/huge_pages.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>

namespace sg::raster {
namespace {

TEST(HugePageAllocator, LargeArraysAreAlignedToHugePagesAndHoldTheirValues) {
  constexpr size_t kHuge = HugePageAllocator<float>::kHugePage;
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

}  // namespace
}  // namespace sg::raster
