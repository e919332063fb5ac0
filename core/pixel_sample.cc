#include "core/pixel_sample.h"

namespace sg {
namespace {

// Uniform in [0, 1) from a pixel index and a seed (splitmix64's finaliser).
double PixelHash(uint64_t t, uint64_t seed) {
  uint64_t h = t * 0x9E3779B97F4A7C15ULL ^ seed;
  h ^= h >> 30;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 27;
  h *= 0x94D049BB133111EBULL;
  h ^= h >> 31;
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

}  // namespace

bool PixelSample::Takes(uint64_t pixel) const { return all() || PixelHash(pixel, seed) < fraction; }

std::vector<uint8_t> PixelSample::Mask(int64_t pixels) const {
  std::vector<uint8_t> mask(static_cast<size_t>(pixels));
  for (int64_t t = 0; t < pixels; ++t) mask[t] = Takes(static_cast<uint64_t>(t));
  return mask;
}

}  // namespace sg
