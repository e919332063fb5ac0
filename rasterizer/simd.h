// SIMD primitives of the pixel loops, as GCC vector extensions: one lane per column of a tile row
// (16 lanes: one AVX-512 register, split by GCC on narrower machines; GCC 12 does not vectorise
// the scalar loops) or of a half row (8 lanes), lane masks as bits, lane sums in a fixed order, and
// FastExp on lanes. Everything is inline: a vector passed by value has an ABI that depends on
// -march, so vectors never cross a call between translation units.
#pragma once

#if defined(__SSE4_1__)
#include <immintrin.h>
#endif

#include <cstdint>
#include <cstring>

#include "rasterizer/blend_math.h"

namespace sg::raster {

using vf = float __attribute__((vector_size(64)));  // a tile row
using vi = int32_t __attribute__((vector_size(64)));
using v8f = float __attribute__((vector_size(32)));  // a half row
using v8i = int32_t __attribute__((vector_size(32)));
using v4f = float __attribute__((vector_size(16)));

// The vector types of rows (16 lanes) and half rows (8 lanes).
template <int L>
struct Row;
template <>
struct Row<16> {
  using F = vf;
  using I = vi;
  static constexpr I kColumns = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
};
template <>
struct Row<8> {
  using F = v8f;
  using I = v8i;
  static constexpr I kColumns = {0, 1, 2, 3, 4, 5, 6, 7};
};

template <typename V>
inline V Load(const void* p) {
  V v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
template <typename V>
inline void Store(void* p, const V& v) {
  std::memcpy(p, &v, sizeof(v));
}

// Lane l of a mask as bit l.
inline uint32_t Bits(vi m) {
#if defined(__AVX512F__)
  const __m512i x = Load<__m512i>(&m);
  return _mm512_test_epi32_mask(x, x);
#else
  uint32_t bits = 0;
  for (int l = 0; l < 16; ++l) bits |= uint32_t{m[l] != 0} << l;
  return bits;
#endif
}
inline uint32_t Bits(v8i m) {
#if defined(__AVX2__)
  return static_cast<uint32_t>(_mm256_movemask_ps(Load<__m256>(&m)));
#else
  uint32_t bits = 0;
  for (int l = 0; l < 8; ++l) bits |= uint32_t{m[l] != 0} << l;
  return bits;
#endif
}
// Lanes set in a mask, and whether any is.
template <typename I>
inline int Count(I m) {
  return __builtin_popcount(Bits(m));
}
template <typename I>
inline bool Any(I m) {
  return Bits(m) != 0;
}

// Lane sum in a fixed order (halves, then quarters, then pairs). A half row's sum equals the sum
// of the full row holding it with zeros in the other half.
inline float Sum(v8f v) {
  const char* bytes = reinterpret_cast<const char*>(&v);
  const v4f s4 = Load<v4f>(bytes) + Load<v4f>(bytes + sizeof(v4f));
  return (s4[0] + s4[2]) + (s4[1] + s4[3]);
}
inline float Sum(vf v) {
  const char* bytes = reinterpret_cast<const char*>(&v);
  return Sum(Load<v8f>(bytes) + Load<v8f>(bytes + sizeof(v8f)));
}

// e 2^n for SIMD lanes; with AVX-512 one vscalefps instead of four instructions.
template <typename F>
inline F TimesPow2V(F e, F n) {
  using I = decltype(e < e);  // NOLINT(misc-redundant-expression): the mask type of F
  return TimesPow2ByBits(e, n, [](F v) { return __builtin_convertvector(v, I); });
}
#if defined(__AVX512F__) && defined(__AVX512VL__)
template <>
inline vf TimesPow2V(vf e, vf n) {
  const __m512 r = _mm512_maskz_scalef_ps(0xffff, Load<__m512>(&e), Load<__m512>(&n));
  return Load<vf>(&r);
}
template <>
inline v8f TimesPow2V(v8f e, v8f n) {
  const __m256 r = _mm256_maskz_scalef_ps(0xff, Load<__m256>(&e), Load<__m256>(&n));
  return Load<v8f>(&r);
}
#endif
// FastExp (blend_math.h) on lanes: the same bits in every lane as the scalar.
template <typename F>
inline F FastExpV(F x) {
  return FastExpOf(x, [](F e, F n) { return TimesPow2V(e, n); });
}

}  // namespace sg::raster
