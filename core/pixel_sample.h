// A sample of an image's pixels: each pixel is taken with probability `fraction`, decided by a hash
// of its index and `seed`, so that the same (seed, fraction) names the same pixels wherever it is
// evaluated (the render that blends the feature channels there, the losses that read them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace sg {

struct PixelSample {
  double fraction = 1.0;
  uint64_t seed = 0;

  bool all() const { return fraction >= 1.0; }
  bool Takes(uint64_t pixel) const;
  // Per pixel of an image of `pixels`: 1 when taken.
  std::vector<uint8_t> Mask(int64_t pixels) const;
};

}  // namespace sg
