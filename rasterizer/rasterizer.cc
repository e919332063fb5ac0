#include "rasterizer/rasterizer.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#if defined(__SSE4_1__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "rasterizer/blend_math.h"
#include "rasterizer/projection.h"

namespace sg::raster {
namespace {

// Milliseconds since `since`, which moves to now: consecutive calls time consecutive phases.
double Lap(std::chrono::steady_clock::time_point* since) {
  const auto now = std::chrono::steady_clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - *since).count();
  *since = now;
  return ms;
}

constexpr int kTile = 16;  // BasicRasterizer<S>::kTileSize
constexpr int kTilePixels = kTile * kTile;
// Per-Gaussian record of the forward kept for the per-tile passes.
// kOpacity is 0 for Gaussians that are not visible (a visible one's is at least 1/255); kExtent2
// is the Mahalanobis radius² where alpha can reach 1/255.
enum Field { kU, kV, kA, kB, kC, kOpacity, kDepth, kHalfWidth, kHalfHeight, kExtent2, kFields };

// The pixels of a tile (local columns and rows, inclusive) that a Gaussian's extent reaches.
struct SubRect {
  int x0, x1, y0, y1;
  bool empty() const { return x0 > x1 || y0 > y1; }
};
template <typename S>
inline SubRect Reach(const S* rec, int tile_x0, int tile_y0) {
#if defined(__SSE4_1__)
  if constexpr (std::is_same_v<S, float>) {
    // The four bounds in the lanes of one register, without branches (std::clamp's mispredict on
    // every other pair): lanes x lo, x hi, y lo, y hi; ceil(t) = -floor(-t) on the lo lanes.
    const __m128 sign = _mm_setr_ps(-1, 1, -1, 1);
    const float u = rec[kU], v = rec[kV], hw = rec[kHalfWidth], hh = rec[kHalfHeight];
    const __m128 edge = _mm_sub_ps(_mm_setr_ps(u - hw, u + hw, v - hh, v + hh), _mm_set1_ps(0.5f));
    const __m128 origin = _mm_cvtepi32_ps(_mm_setr_epi32(tile_x0, tile_x0, tile_y0, tile_y0));
    const __m128 local = _mm_sub_ps(_mm_mul_ps(_mm_floor_ps(_mm_mul_ps(edge, sign)), sign), origin);
    const __m128 lo = _mm_setr_ps(0, -1, 0, -1),
                 hi = _mm_setr_ps(kTile, kTile - 1, kTile, kTile - 1);
    const __m128i bounds = _mm_cvttps_epi32(_mm_min_ps(_mm_max_ps(local, lo), hi));
    return {_mm_cvtsi128_si32(bounds), _mm_extract_epi32(bounds, 1), _mm_extract_epi32(bounds, 2),
            _mm_extract_epi32(bounds, 3)};
  }
#endif
  auto lo = [](S edge, int origin) {
    return static_cast<int>(std::clamp<S>(std::ceil(edge - S(0.5)) - origin, S(0), S(kTile)));
  };
  auto hi = [](S edge, int origin) {
    return static_cast<int>(std::clamp<S>(std::floor(edge - S(0.5)) - origin, S(-1), S(kTile - 1)));
  };
  return {lo(rec[kU] - rec[kHalfWidth], tile_x0), hi(rec[kU] + rec[kHalfWidth], tile_x0),
          lo(rec[kV] - rec[kHalfHeight], tile_y0), hi(rec[kV] + rec[kHalfHeight], tile_y0)};
}

// What a pair blended in the forward, for its backward: bit ly (< 16) when it blended some pixel of
// tile row ly, bit 16 + lx when some pixel of tile column lx. Exactly these pixels get gradients
// (they are the ones whose last blend is at or behind the pair, with alpha >= 1/255), so the
// backward skips the other rows without evaluating them and narrows the box to these columns.
constexpr uint32_t kAllUsed = 0xffffffffu;

// A tile's pairs visit Gaussians in depth order, i.e. scattered in memory: the pair loops ask
// for the records of the Gaussian kPrefetch pairs ahead while they work on the current one.
constexpr int kPrefetch = 8;
template <typename S>
inline void Prefetch(const S* rec, const S* values) {
  __builtin_prefetch(rec);
  __builtin_prefetch(rec + kFields - 1);
  __builtin_prefetch(values);
}

// Minimum over the rectangle [x0, x1] x [y0, y1] (offsets from the mean) of the quadratic form
// A x² + 2 B x y + C y² of a positive definite conic; b_a = B / A and b_c = B / C give the
// minimising y on a vertical side (-b_c x) and x on a horizontal one (-b_a y). F is a scalar or
// SIMD lanes (one rectangle per lane).
template <typename F, typename S>
F MinQuadratic(S A, S B, S C, S b_a, S b_c, F x0, F x1, F y0, F y1) {
  auto q = [&](F x, F y) { return A * x * x + 2 * B * x * y + C * y * y; };
  auto clamp = [](F v, F lo, F hi) { return MinOf<F>(MaxOf<F>(v, lo), hi); };
  F best = MinOf<F>(q(x0, clamp(-b_c * x0, y0, y1)), q(x1, clamp(-b_c * x1, y0, y1)));
  best = MinOf<F>(best, q(clamp(-b_a * y0, x0, x1), y0));
  best = MinOf<F>(best, q(clamp(-b_a * y1, x0, x1), y1));
  const F zero{};
  return (x0 <= zero) & (zero <= x1) & (y0 <= zero) & (zero <= y1) ? zero : best;
}

// Blends one Gaussian into pixels [x_begin, x_end) of one image row (pixel columns x, stored at
// T[x - x_begin] ...): the scalar form, used in double precision.
// Returns the number of pixels blended; adds the pixels that stopped to *stopped.
template <typename S>
inline int32_t BlendRow(int x_begin, int x_end, S dy, S u, S A, S B, S C, S opacity, int32_t rank,
                        S* __restrict T, S* __restrict w, int32_t* __restrict last,
                        int32_t* __restrict done, int32_t* stopped) {
  int32_t blended = 0, stops = 0;
  for (int i = 0; i < x_end - x_begin; ++i) {
    const S dx = (static_cast<S>(x_begin + i) + 0.5f) - u;
    const S power = Power(A, B, C, dx, dy);
    const S alpha = MinOf<S>(opacity * BlendExp(power), kMaxAlpha);
    const int32_t live = (done[i] == 0) & (power <= 0) & (alpha >= kMinAlpha);
    const S next_T = T[i] * (1 - alpha);
    const int32_t stop = live & (next_T < kMinTransmittance);
    const int32_t use = live & !stop;
    w[i] = use ? alpha * T[i] : 0.0f;
    T[i] = use ? next_T : T[i];
    last[i] = use ? rank : last[i];
    done[i] |= stop;
    blended += use;
    stops += stop;
  }
  *stopped += stops;
  return blended;
}

// The float pixel loops run one SIMD lane per column of a tile row (GCC vector extensions: one
// AVX-512 register, split by GCC on narrower machines; GCC 12 does not vectorise the scalar
// loops). Per Gaussian-tile pair only ~35 pixels are evaluated, so whole rows with the columns
// outside the pair's box masked off keep the per-pair bookkeeping small. Boxes within 8 columns
// (mostly footprints clipped at a tile's side) use rows of 8 lanes from the box's first column (at
// most 8), which cost half as much where 512-bit operations run as two 256-bit ones; a lane
// computes the same bits either way, so the forward and the backward may choose differently.
using vf = float __attribute__((vector_size(4 * kTile)));
using vi = int32_t __attribute__((vector_size(4 * kTile)));
using v8f = float __attribute__((vector_size(32)));
using v8i = int32_t __attribute__((vector_size(32)));
using v4f = float __attribute__((vector_size(16)));
static_assert(kTile == 16, "a row is one 16-lane vector, a half row one 8-lane vector");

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
  using I = decltype(e < e);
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
template <typename F>
inline F FastExpV(F x) {
  return FastExpOf(x, [](F e, F n) { return TimesPow2V(e, n); });
}

// Pixel centres of L columns starting at image column x0, minus the mean.
template <int L>
inline typename Row<L>::F ColumnOffsets(int x0, float u) {
  using F = typename Row<L>::F;
  return (__builtin_convertvector(Row<L>::kColumns + x0, F) + 0.5f) - u;
}

// A Gaussian's alpha at the pixels of a row (power, its exp G, and alpha before and after the
// clamp): one definition for the forward and the backward, so that both make the same decisions.
template <typename F>
struct RowAlpha {
  F power, G, raw, alpha;
};
template <typename F>
inline RowAlpha<F> AlphaAt(const F& Adxdx, const F& Bdx, float C, float opacity, float dy) {
  RowAlpha<F> a;
  a.power = -0.5f * (Adxdx + C * dy * dy) - Bdx * dy;
  a.G = FastExpV(a.power);
  a.raw = opacity * a.G;
  a.alpha = a.raw < kMaxAlpha ? a.raw : F{} + kMaxAlpha;
  return a;
}

// Per-pixel state of one tile in the forward: transmittance, index past the last Gaussian
// blended, a stop flag (int, for the SIMD masks), and the blended channels and depth.
template <typename S>
struct ForwardTile {
  int x0, y0, channels;
  alignas(64) std::array<S, kTilePixels> T, depth;
  alignas(64) std::array<int32_t, kTilePixels> last, done;
  std::vector<S> acc;  // channels x pixels
};

// Blends one Gaussian (projection record `rec`, channel values `values`) into the pixels `box` of
// a tile, adding its values and depth times the blend weights; returns how many pixels stopped.
// The scalar form, used in double precision.
template <typename S>
int BlendBox(const S* rec, const S* values, bool depth, const SubRect& box, int32_t rank,
             ForwardTile<S>* tile, uint32_t* used) {
  *used = kAllUsed;  // not tracked: the backward takes the whole box
  int32_t stopped = 0;
  const int n = box.x1 - box.x0 + 1;
  for (int ly = box.y0; ly <= box.y1; ++ly) {
    const S dy = (static_cast<S>(tile->y0 + ly) + 0.5f) - rec[kV];
    const int at = ly * kTile + box.x0;
    S w[kTile];
    const int blended =
        BlendRow(tile->x0 + box.x0, tile->x0 + box.x1 + 1, dy, rec[kU], rec[kA], rec[kB], rec[kC],
                 rec[kOpacity], rank, &tile->T[at], w, &tile->last[at], &tile->done[at], &stopped);
    if (blended == 0) continue;
    for (int c = 0; c < tile->channels; ++c) {
      S* a = &tile->acc[static_cast<size_t>(c) * kTilePixels + at];
      for (int i = 0; i < n; ++i) a[i] += values[c] * w[i];
    }
    if (depth)
      for (int i = 0; i < n; ++i) tile->depth[at + i] += rec[kDepth] * w[i];
  }
  return stopped;
}

// The float form: the same operations in the same order as BlendRow and FastExp, so the
// backward's recomputation of each alpha agrees bit for bit. L lanes from tile column h.
template <int L>
__attribute__((always_inline)) inline int BlendBoxRows(const float* rec, const float* values,
                                                       bool depth, const SubRect& box, int32_t rank,
                                                       int h, ForwardTile<float>* tile,
                                                       uint32_t* used) {
  using F = typename Row<L>::F;
  using I = typename Row<L>::I;
  const I columns = Row<L>::kColumns + h;
  const I valid = (columns >= box.x0) & (columns <= box.x1);
  const float A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity];
  const F dx = ColumnOffsets<L>(tile->x0 + h, rec[kU]);
  const F Adxdx = A * dx * dx, Bdx = B * dx;
  int stopped = 0;
  uint32_t rows_used = 0;
  I columns_used{};
  auto blend_row = [&](int ly, const RowAlpha<F>& a) {
    const int row = ly * kTile + h;
    F T = Load<F>(&tile->T[row]);
    I done = Load<I>(&tile->done[row]);
    const I live = valid & (done == 0) & (a.power <= 0) & (a.alpha >= kMinAlpha);
    const F next_T = T * (1 - a.alpha);
    const I stop = live & (next_T < kMinTransmittance);
    const I use = live & ~stop;
    // No data-dependent branches: masked updates cost less than mispredicted skips.
    stopped += Count(stop);
    Store(&tile->done[row], done | (stop & 1));
    rows_used |= uint32_t{Any(use)} << ly;
    columns_used |= use;
    const F w = use ? a.alpha * T : F{};
    Store(&tile->T[row], use ? next_T : T);
    Store(&tile->last[row], use ? I{} + rank : Load<I>(&tile->last[row]));
    // The weights stay in registers: channel accumulation fused into the row pass.
    float* acc = &tile->acc[row];
    for (int c = 0; c < tile->channels; ++c, acc += kTilePixels)
      Store(acc, Load<F>(acc) + values[c] * w);
    if (depth) Store(&tile->depth[row], Load<F>(&tile->depth[row]) + rec[kDepth] * w);
  };
  // Rows in twos: the two alphas' exp chains are independent, so the core overlaps them.
  for (int ly = box.y0; ly <= box.y1; ly += 2) {
    const float dy = (static_cast<float>(tile->y0 + ly) + 0.5f) - rec[kV];
    const float dy1 = (static_cast<float>(tile->y0 + ly + 1) + 0.5f) - rec[kV];
    const RowAlpha<F> a0 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy),
                      a1 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy1);
    blend_row(ly, a0);
    if (ly + 1 <= box.y1) blend_row(ly + 1, a1);
  }
  *used = rows_used | Bits(columns_used) << (16 + h);
  return stopped;
}
int BlendBox(const float* rec, const float* values, bool depth, const SubRect& box, int32_t rank,
             ForwardTile<float>* tile, uint32_t* used) {
  // 8 lanes when the box spans at most 8 columns, else 16.
  if (box.x1 - box.x0 < 8)
    return BlendBoxRows<8>(rec, values, depth, box, rank, std::min(box.x0, 8), tile, used);
  return BlendBoxRows<16>(rec, values, depth, box, rank, 0, tile, used);
}

// Per-pixel state of one tile in the backward, swept back to front: transmittance in front of
// the current Gaussian, the upstream depth gradient, the gradient through the final transmittance
// (alpha output minus background, times the final T), and what shows through from behind: the
// blended depth and the blended <values, upstream image gradient> (one number per pixel rather
// than one per channel, since d pixel / d alpha only needs that dot product).
template <typename S>
struct BackwardTile {
  int x0, y0, width;  // width: columns inside the image
  alignas(64) std::array<S, kTilePixels> T, g_final, g_depth, rec_depth, rec_dot;
  alignas(64) std::array<int32_t, kTilePixels> last;
  std::vector<S> lanes;  // channels x kTile: per-lane channel gradient sums of the SIMD form
};

template <typename S>
struct BackwardInputs {
  const S* grad_image;  // channels x H x W
  bool depth;
  int W, H, channels;
};

// Gradients of one Gaussian-tile pair, written to its record `grads`.
enum PairField { kGu, kGv, kGA, kGB, kGC, kGOpacity, kGDepth, kPairFields };

// The scalar form, used in double precision: per pixel of the box that blended the Gaussian, undo
// its blend (T), then chain the pixel's upstream gradients to alpha and on to the 2D mean, conic
// and opacity; channel gradients follow the grads' kPairFields entries.
template <typename S>
void PairGradients(const S* rec, const S* values, const SubRect& box, uint32_t /*used*/,
                   int32_t rank, const BackwardInputs<S>& in, BackwardTile<S>* tile, S* grads) {
  const size_t plane = static_cast<size_t>(in.W) * in.H;
  std::fill_n(grads, kPairFields + in.channels, S(0));
  for (int ly = box.y0; ly <= box.y1; ++ly)
    for (int lx = box.x0; lx <= box.x1; ++lx) {
      const int k = ly * kTile + lx;
      if (rank > tile->last[k]) continue;
      const S dx = (static_cast<S>(tile->x0 + lx) + 0.5f) - rec[kU];
      const S dy = (static_cast<S>(tile->y0 + ly) + 0.5f) - rec[kV];
      const S power = Power(rec[kA], rec[kB], rec[kC], dx, dy);
      if (power > 0) continue;
      const S G = BlendExp(power);
      const S raw_alpha = rec[kOpacity] * G;
      const S alpha = MinOf<S>(raw_alpha, kMaxAlpha);
      if (alpha < kMinAlpha) continue;
      S& T = tile->T[k];
      T /= (1 - alpha);  // transmittance in front of this Gaussian
      const S w = alpha * T;
      const S* gp = in.grad_image + static_cast<size_t>(tile->y0 + ly) * in.W + tile->x0 + lx;
      S vg = 0;
      for (int c = 0; c < in.channels; ++c) {
        grads[kPairFields + c] += w * gp[c * plane];
        vg += values[c] * gp[c * plane];
      }
      // d pixel / d alpha: own colour minus what shows through from behind, scaled by T.
      S d_alpha = (vg - tile->rec_dot[k]) * T;
      tile->rec_dot[k] = alpha * vg + (1 - alpha) * tile->rec_dot[k];
      // The background and the alpha output see the final transmittance.
      d_alpha += tile->g_final[k] / (1 - alpha);
      if (in.depth) {
        d_alpha += (rec[kDepth] - tile->rec_depth[k]) * T * tile->g_depth[k];
        tile->rec_depth[k] = alpha * rec[kDepth] + (1 - alpha) * tile->rec_depth[k];
        grads[kGDepth] += w * tile->g_depth[k];
      }
      if (raw_alpha > kMaxAlpha) continue;  // clamped: alpha does not move
      const S d_power = G * (rec[kOpacity] * d_alpha);
      grads[kGOpacity] += G * d_alpha;
      grads[kGu] += d_power * (rec[kA] * dx + rec[kB] * dy);
      grads[kGv] += d_power * (rec[kC] * dy + rec[kB] * dx);
      grads[kGA] += d_power * (-0.5f * dx * dx);
      grads[kGB] += d_power * (-dx * dy);
      grads[kGC] += d_power * (-0.5f * dy * dy);
    }
}

// Columns [0, n) of an image row starting at tile column h; the lanes past the image's right edge
// read zero.
template <typename F>
inline F LoadImageRow(const float* p, int n) {
  constexpr int L = sizeof(F) / sizeof(float);
  if (n >= L) return Load<F>(p);
  F v{};
  if (n > 0) std::memcpy(&v, p, n * sizeof(float));
  return v;
}

// The float form: the scalar form's arithmetic L lanes of a tile row at a time, from tile column
// h (8 lanes when the box spans at most 8 columns, as in the forward). The geometry
// gradients are gathered as moments of d power over the pixel offsets (sum dp, dp dx, dp dy,
// dp dx², dp dx dy, dp dy²), from which the mean's and the conic's gradients follow once per
// pair: six multiply-adds per row instead of five masked products. Lane sums are reduced once
// per pair, in a fixed order. With NC > 0 channels known at compile time (RGB) their per-lane sums
// stay in registers, else they go through tile->lanes.
template <int L, int NC>
__attribute__((always_inline)) inline void PairGradientRows(
    const float* rec, const float* values, const SubRect& box, uint32_t rows, int32_t rank, int h,
    const BackwardInputs<float>& in, BackwardTile<float>* tile, float* grads) {
  using F = typename Row<L>::F;
  using I = typename Row<L>::I;
  const size_t plane = static_cast<size_t>(in.W) * in.H;
  const I columns = Row<L>::kColumns + h;
  const I valid = (columns >= box.x0) & (columns <= box.x1);
  const float A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity], depth = rec[kDepth];
  const F dx = ColumnOffsets<L>(tile->x0 + h, rec[kU]);
  const F Adxdx = A * dx * dx, Bdx = B * dx, dxdx = dx * dx;
  F s0{}, sx{}, sy{}, sxx{}, sxy{}, syy{}, acc_d{};
  F acc_c[NC > 0 ? NC : 1] = {};
  const int channels = NC > 0 ? NC : in.channels;
  const int width = tile->width - h;
  float* lanes = tile->lanes.data();
  if (NC == 0) std::fill_n(lanes, static_cast<size_t>(channels) * L, 0.0f);
  auto row_gradients = [&](int ly, float dy, const I& live, const RowAlpha<F>& a) {
    const int row = ly * kTile + h;
    const I m = live & (a.power <= 0) & (a.alpha >= kMinAlpha);
    if (!Any(m)) return;
    const F inv = 1 / (1 - a.alpha);  // one division for the two uses below
    F T = Load<F>(&tile->T[row]);
    T = m ? T * inv : T;
    Store(&tile->T[row], T);
    const F w = m ? a.alpha * T : F{};
    const float* gp = in.grad_image + static_cast<size_t>(tile->y0 + ly) * in.W + tile->x0 + h;
    F vg{};
    for (int c = 0; c < channels; ++c) {
      const F g = LoadImageRow<F>(gp + c * plane, width);
      if (NC > 0)
        acc_c[NC > 0 ? c : 0] += w * g;
      else
        Store(lanes + c * L, Load<F>(lanes + c * L) + w * g);
      vg += values[c] * g;
    }
    const F rd = Load<F>(&tile->rec_dot[row]);
    const F am = m ? a.alpha : F{};
    F d_alpha = (vg - rd) * T;
    Store(&tile->rec_dot[row], rd + am * (vg - rd));
    d_alpha += Load<F>(&tile->g_final[row]) * inv;
    if (in.depth) {
      const F gd = Load<F>(&tile->g_depth[row]), rdep = Load<F>(&tile->rec_depth[row]);
      d_alpha += (depth - rdep) * T * gd;
      Store(&tile->rec_depth[row], rdep + am * (depth - rdep));
      acc_d += w * gd;
    }
    const I mg = m & (a.raw <= kMaxAlpha);  // clamped alphas do not move
    const F dp = mg ? a.G * (opacity * d_alpha) : F{};
    s0 += dp;
    sx += dp * dx;
    sxx += dp * dxdx;
    const F dpy = dp * dy;
    sy += dpy;
    sxy += dpy * dx;
    syy += dpy * dy;
  };
  // The lanes of row ly that blended this pair (the row blended it at all, the pixel's last blend
  // is not in front of it).
  auto live_in = [&](int ly) {
    return ly <= box.y1 && (rows >> ly & 1) ? valid & (rank <= Load<I>(&tile->last[ly * kTile + h]))
                                            : I{};
  };
  // Rows in twos, as in the forward; rows where no pixel is live are skipped.
  for (int ly = box.y0; ly <= box.y1; ly += 2) {
    const I live0 = live_in(ly), live1 = live_in(ly + 1);
    const bool first = Any(live0), second = Any(live1);
    if (!first && !second) continue;
    const float dy = (static_cast<float>(tile->y0 + ly) + 0.5f) - rec[kV];
    const float dy1 = (static_cast<float>(tile->y0 + ly + 1) + 0.5f) - rec[kV];
    const RowAlpha<F> a0 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy),
                      a1 = AlphaAt(Adxdx, Bdx, Cc, opacity, dy1);
    if (first) row_gradients(ly, dy, live0, a0);
    if (second) row_gradients(ly + 1, dy1, live1, a1);
  }
  const float S0 = Sum(s0), Sx = Sum(sx), Sy = Sum(sy);
  grads[kGu] = A * Sx + B * Sy;
  grads[kGv] = Cc * Sy + B * Sx;
  grads[kGA] = -0.5f * Sum(sxx);
  grads[kGB] = -Sum(sxy);
  grads[kGC] = -0.5f * Sum(syy);
  grads[kGOpacity] = S0 / opacity;  // sum of G d_alpha; a visible Gaussian's opacity is >= 1/255
  grads[kGDepth] = Sum(acc_d);
  for (int c = 0; c < channels; ++c)
    grads[kPairFields + c] = Sum(NC > 0 ? acc_c[NC > 0 ? c : 0] : Load<F>(lanes + c * L));
}
template <int L>
void PairGradientRowsOf(const float* rec, const float* values, const SubRect& box, uint32_t rows,
                        int32_t rank, int h, const BackwardInputs<float>& in,
                        BackwardTile<float>* tile, float* grads) {
  if (in.channels == 3)
    return PairGradientRows<L, 3>(rec, values, box, rows, rank, h, in, tile, grads);
  PairGradientRows<L, 0>(rec, values, box, rows, rank, h, in, tile, grads);
}
void PairGradients(const float* rec, const float* values, const SubRect& reach, uint32_t used,
                   int32_t rank, const BackwardInputs<float>& in, BackwardTile<float>* tile,
                   float* grads) {
  const uint32_t rows = used & 0xffffu, columns = used >> 16;
  if (rows == 0 || reach.empty()) {
    std::fill_n(grads, kPairFields + in.channels, 0.0f);
    return;
  }
  // The rows and columns the forward blended (within the reach when not tracked).
  SubRect box = reach;
  box.y0 = std::max(box.y0, __builtin_ctz(rows));
  box.y1 = std::min(box.y1, 31 - __builtin_clz(rows));
  box.x0 = std::max(box.x0, __builtin_ctz(columns));
  box.x1 = std::min(box.x1, 31 - __builtin_clz(columns));
  if (box.x1 - box.x0 < 8)
    return PairGradientRowsOf<8>(rec, values, box, rows, rank, std::min(box.x0, 8), in, tile,
                                 grads);
  PairGradientRowsOf<16>(rec, values, box, rows, rank, 0, in, tile, grads);
}

struct TileGrid {
  int cols, rows;
  explicit TileGrid(const RasterCamera& c)
      : cols((c.width + kTile - 1) / kTile), rows((c.height + kTile - 1) / kTile) {}
  int count() const { return cols * rows; }
};

// Column and row of lane l when a Gaussian's tiles, n columns wide (at most 16 tiles), are laid
// out over the lanes row by row.
struct TileLanes {
  std::array<std::array<int32_t, kTile>, kTile + 1> column{}, row{};
  constexpr TileLanes() {
    for (int n = 1; n <= kTile; ++n)
      for (int l = 0; l < kTile; ++l) {
        column[n][l] = l % n;
        row[n][l] = l / n;
      }
  }
};
constexpr TileLanes kTileLanes;

// Calls f(tile) for every tile whose pixel centres the Gaussian can reach with alpha >= 1/255,
// row by row. The exact ellipse-rectangle test runs in SIMD lanes, one tile per lane, for the
// float records of up to 16 tiles (nearly every Gaussian).
template <typename S, typename F>
void ForEachTile(const S* rec, const TileGrid& grid, const RasterCamera& cam, F&& f) {
  const S u = rec[kU], v = rec[kV], half_width = rec[kHalfWidth], half_height = rec[kHalfHeight];
  // Pixel centres i + 0.5 within the extent's bounding box (clamped before the integer cast, as
  // footprints can be huge).
  auto first = [](S lo, int n) {
    return static_cast<int>(std::clamp<S>(std::ceil(lo - S(0.5)), S(0), S(n)));
  };
  auto last = [](S hi, int n) {
    return static_cast<int>(std::clamp<S>(std::floor(hi - S(0.5)), S(-1), S(n - 1)));
  };
  const int x_lo = first(u - half_width, cam.width), x_hi = last(u + half_width, cam.width);
  const int y_lo = first(v - half_height, cam.height), y_hi = last(v + half_height, cam.height);
  if (x_lo > x_hi || y_lo > y_hi) return;
  const S b_a = rec[kB] / rec[kA], b_c = rec[kB] / rec[kC];
  const int tx0 = x_lo / kTile, ty0 = y_lo / kTile;
  const int nx = x_hi / kTile - tx0 + 1, ny = y_hi / kTile - ty0 + 1;
  if constexpr (std::is_same_v<S, float>) {
    if (nx * ny <= kTile) {
      const vi column = Load<vi>(kTileLanes.column[nx].data()) + tx0;
      const vi row = Load<vi>(kTileLanes.row[nx].data()) + ty0;
      // The tile's pixels within the bounding box, as in the scalar loop below.
      auto offsets = [](vi tile, int lo, int hi, S mean, vf* a, vf* b) {
        const vi begin = tile * kTile, end = begin + (kTile - 1);
        *a = __builtin_convertvector(begin > lo ? begin : lo, vf) + 0.5f - mean;
        *b = __builtin_convertvector(end < hi ? end : hi, vf) + 0.5f - mean;
      };
      vf x0, x1, y0, y1;
      offsets(column, x_lo, x_hi, u, &x0, &x1);
      offsets(row, y_lo, y_hi, v, &y0, &y1);
      const vi hit =
          (Row<kTile>::kColumns < nx * ny) &
          (MinQuadratic(rec[kA], rec[kB], rec[kC], b_a, b_c, x0, x1, y0, y1) <= rec[kExtent2]);
      for (uint32_t bits = Bits(hit); bits != 0; bits &= bits - 1) {
        const int l = __builtin_ctz(bits);
        f(row[l] * grid.cols + column[l]);
      }
      return;
    }
  }
  for (int ty = ty0; ty < ty0 + ny; ++ty) {
    for (int tx = tx0; tx < tx0 + nx; ++tx) {
      // Exact ellipse-rectangle test over the tile's pixel centres.
      const S x0 = std::max(tx * kTile, x_lo) + 0.5f - u;
      const S x1 = std::min(tx * kTile + kTile - 1, x_hi) + 0.5f - u;
      const S y0 = std::max(ty * kTile, y_lo) + 0.5f - v;
      const S y1 = std::min(ty * kTile + kTile - 1, y_hi) + 0.5f - v;
      if (MinQuadratic(rec[kA], rec[kB], rec[kC], b_a, b_c, x0, x1, y0, y1) <= rec[kExtent2])
        f(ty * grid.cols + tx);
    }
  }
}

// The indices of the visible Gaussians (kOpacity > 0) ordered by the float value of their depth,
// stably (ties keep the index order, as in the reference renderer): an LSD radix sort of (key,
// index) items, 8 bits a pass, the key being the float's bits mapped to unsigned integers of the
// same order. The four digits' counts are taken in the pass that makes the items, and a pass whose
// digit is the same for every item is skipped (the top byte, when the depths are within a factor
// of two or so). Serial: split over threads, its passes took longer than they saved.
// `items` and `next` are scratch.
template <typename S>
void SortVisibleByDepth(const HugeVector<S>& records, int count, HugeVector<uint32_t>* order,
                        HugeVector<uint64_t>* items, HugeVector<uint64_t>* next) {
  constexpr int kDigitBits = 8, kDigits = 1 << kDigitBits, kPasses = 32 / kDigitBits;
  std::array<std::array<uint32_t, kDigits>, kPasses> start{};  // counts, then cursors
  items->resize(static_cast<size_t>(count));
  size_t n = 0;
  for (int i = 0; i < count; ++i) {
    const S* rec = &records[static_cast<size_t>(i) * kFields];
    if (!(rec[kOpacity] > 0)) continue;
    const float depth = static_cast<float>(rec[kDepth]);
    uint32_t bits;
    std::memcpy(&bits, &depth, sizeof(bits));
    const uint32_t key = bits & 0x80000000u ? ~bits : bits | 0x80000000u;
    for (int p = 0; p < kPasses; ++p) ++start[p][key >> (kDigitBits * p) & (kDigits - 1)];
    (*items)[n++] = uint64_t{key} << 32 | static_cast<uint32_t>(i);
  }
  items->resize(n);
  next->resize(n);
  for (int p = 0; p < kPasses; ++p) {
    const int shift = 32 + kDigitBits * p;
    if (std::find(start[p].begin(), start[p].end(), n) != start[p].end()) continue;
    uint32_t at = 0;
    for (uint32_t& cursor : start[p]) at += std::exchange(cursor, at);
    uint32_t* cursor = start[p].data();
    const uint64_t* from = items->data();
    uint64_t* to = next->data();
    for (size_t k = 0; k < n; ++k) to[cursor[from[k] >> shift & (kDigits - 1)]++] = from[k];
    items->swap(*next);
  }
  order->resize(n);
  for (size_t k = 0; k < n; ++k) (*order)[k] = static_cast<uint32_t>((*items)[k]);
}

}  // namespace

template <typename S>
void BasicRasterizer<S>::Forward(const RasterCamera& camera, const GaussianInputs& gaussians,
                                 const RenderOptions& options, RenderOutput* output) {
  if (camera.width <= 0 || camera.height <= 0) throw std::invalid_argument("empty image");
  if (gaussians.channels <= 0) throw std::invalid_argument("no channels");
  camera_ = camera;
  gaussians_ = gaussians;
  options_ = options;
  const int N = gaussians.count, C = gaussians.channels;
  const TileGrid grid(camera);
  const int W = camera.width, H = camera.height;
  auto clock = std::chrono::steady_clock::now();
  PhaseTimes times;
  // 1. Project every Gaussian (independent, parallel).
  projected_.resize(static_cast<size_t>(N) * kFields);  // every record is written below
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 1024), [&](const tbb::blocked_range<int>& r) {
    constexpr int kBatch = 64;
    std::array<Projection<S>, kBatch> batch;
    for (int i0 = r.begin(); i0 < r.end(); i0 += kBatch) {
      const int count = std::min(kBatch, r.end() - i0);
      ProjectBatch(camera, gaussians, i0, count, batch.data());
      for (int k = 0; k < count; ++k) {
        const Projection<S>& p = batch[k];
        S* rec = &projected_[static_cast<size_t>(i0 + k) * kFields];
        rec[kU] = p.u;
        rec[kV] = p.v;
        rec[kA] = p.conic[0];
        rec[kB] = p.conic[1];
        rec[kC] = p.conic[2];
        rec[kOpacity] = p.visible ? p.opacity : 0.0f;
        rec[kDepth] = p.depth;
        rec[kHalfWidth] = p.half_width;
        rec[kHalfHeight] = p.half_height;
        rec[kExtent2] = p.extent2;
      }
    }
  });

  times.project = Lap(&clock);
  // 2. Bin into tiles. The visible Gaussians are put in depth order once (a stable radix sort of
  // the float depth: ties keep the index order, as in the reference renderer), then split into
  // fixed blocks (independent of the thread count) that list their tiles and count their pairs
  // per tile, so that they can scatter them in parallel, without atomics, each tile's list coming
  // out in depth order.
  Scratch& w = scratch_;
  const int tiles = grid.count();
  SortVisibleByDepth(projected_, N, &w.order, &w.sort_items, &w.sort_next);
  times.sort = Lap(&clock);
  const int sorted = static_cast<int>(w.order.size());
  w.sorted_records.resize(static_cast<size_t>(sorted) *
                          kFields);  // so that the passes below stream
  tbb::parallel_for(
      tbb::blocked_range<int>(0, sorted, 4096), [&](const tbb::blocked_range<int>& r) {
        for (int k = r.begin(); k < r.end(); ++k) {
          if (k + kPrefetch < r.end())
            __builtin_prefetch(&projected_[static_cast<size_t>(w.order[k + kPrefetch]) * kFields]);
          std::copy_n(&projected_[static_cast<size_t>(w.order[k]) * kFields], kFields,
                      &w.sorted_records[static_cast<size_t>(k) * kFields]);
        }
      });
  const int block_size = std::max(1024, (sorted + 63) / 64);
  const int blocks = (sorted + block_size - 1) / block_size;
  w.sorted = sorted;
  w.block_size = block_size;
  w.blocks = blocks;
  w.block_tile.assign(static_cast<size_t>(blocks) * tiles, 0);  // pairs, then cursors
  w.tiles_of_block.resize(static_cast<size_t>(blocks));
  w.pairs_of_block.resize(static_cast<size_t>(blocks));
  w.tile_count.resize(static_cast<size_t>(sorted));
  visible_.assign(static_cast<size_t>(N), 0);
  tbb::parallel_for(0, blocks, [&](int b) {
    uint32_t* per_tile = &w.block_tile[static_cast<size_t>(b) * tiles];
    std::vector<uint32_t>& list = w.tiles_of_block[b];
    list.clear();
    for (int k = b * block_size; k < std::min(sorted, (b + 1) * block_size); ++k) {
      const size_t before = list.size();
      ForEachTile(&w.sorted_records[static_cast<size_t>(k) * kFields], grid, camera, [&](int t) {
        ++per_tile[t];
        list.push_back(static_cast<uint32_t>(t));
      });
      w.tile_count[k] = static_cast<uint32_t>(list.size() - before);
      visible_[w.order[k]] = w.tile_count[k] > 0;
    }
  });
  tile_ranges_.assign(static_cast<size_t>(tiles) + 1, 0);
  uint32_t num_pairs = 0;
  for (int t = 0; t < tiles; ++t) {
    for (int b = 0; b < blocks; ++b) {
      uint32_t& slot = w.block_tile[static_cast<size_t>(b) * tiles + t];
      const uint32_t n = slot;
      slot = num_pairs;
      num_pairs += n;
    }
    tile_ranges_[t + 1] = num_pairs;
  }
  pair_gaussian_.resize(num_pairs);
  tbb::parallel_for(0, blocks, [&](int b) {
    uint32_t* cursor = &w.block_tile[static_cast<size_t>(b) * tiles];
    const std::vector<uint32_t>& tiles_of = w.tiles_of_block[b];
    std::vector<uint32_t>& pairs_of = w.pairs_of_block[b];
    pairs_of.resize(tiles_of.size());
    size_t q = 0;
    for (int k = b * block_size; k < std::min(sorted, (b + 1) * block_size); ++k)
      for (uint32_t n = 0; n < w.tile_count[k]; ++n, ++q) {
        const uint32_t j = cursor[tiles_of[q]]++;
        pair_gaussian_[j] = w.order[k];
        pairs_of[q] = j;
      }
  });

  times.bin = Lap(&clock);
  // 3. Blend front to back, tile by tile (each tile writes only its own pixels).
  // Every pixel and pair is written by its tile (no serial clearing).
  output->image.resize(static_cast<size_t>(C) * W * H);
  output->alpha.resize(static_cast<size_t>(W) * H);
  output->depth.resize(options.depth ? static_cast<size_t>(W) * H : 0);
  final_transmittance_.resize(static_cast<size_t>(W) * H);
  last_contributor_.resize(static_cast<size_t>(W) * H);
  pair_used_.resize(num_pairs);
  std::vector<int64_t> tile_evaluations(tiles, 0);
  tbb::parallel_for(0, tiles, [&](int t) {
    ForwardTile<S> tile;
    tile.x0 = (t % grid.cols) * kTile;
    tile.y0 = (t / grid.cols) * kTile;
    tile.channels = C;
    tile.acc.assign(static_cast<size_t>(C) * kTilePixels, 0.0f);
    int active = 0;
    for (int k = 0; k < kTilePixels; ++k) {
      tile.T[k] = 1.0f;
      tile.depth[k] = 0.0f;
      tile.last[k] = 0;
      tile.done[k] = tile.x0 + k % kTile >= W || tile.y0 + k / kTile >= H;
      active += !tile.done[k];
    }
    int64_t evaluations = 0;
    uint32_t j = tile_ranges_[t];
    for (; j < tile_ranges_[t + 1] && active > 0; ++j) {
      if (j + kPrefetch < tile_ranges_[t + 1]) {
        const uint32_t ahead = pair_gaussian_[j + kPrefetch];
        Prefetch(&projected_[static_cast<size_t>(ahead) * kFields],
                 gaussians.values + static_cast<size_t>(ahead) * C);
      }
      const uint32_t g = pair_gaussian_[j];
      const S* rec = &projected_[static_cast<size_t>(g) * kFields];
      const SubRect box = Reach(rec, tile.x0, tile.y0);
      if (box.empty()) {
        pair_used_[j] = 0;
        continue;
      }
      evaluations += (box.x1 - box.x0 + 1) * (box.y1 - box.y0 + 1);
      active -= BlendBox(rec, gaussians.values + static_cast<size_t>(g) * C, options.depth, box,
                         static_cast<int32_t>(j - tile_ranges_[t] + 1), &tile, &pair_used_[j]);
    }
    std::fill(pair_used_.begin() + j, pair_used_.begin() + tile_ranges_[t + 1],
              0u);  // behind the last live pixel
    tile_evaluations[t] = evaluations;
    for (int k = 0; k < kTilePixels; ++k) {
      const int x = tile.x0 + k % kTile, y = tile.y0 + k / kTile;
      if (x >= W || y >= H) continue;
      const size_t pixel = static_cast<size_t>(y) * W + x;
      for (int c = 0; c < C; ++c)
        output->image[static_cast<size_t>(c) * W * H + pixel] =
            tile.acc[static_cast<size_t>(c) * kTilePixels + k] +
            tile.T[k] * (options.background ? options.background[c] : 0.0f);
      output->alpha[pixel] = 1 - tile.T[k];
      if (options.depth) output->depth[pixel] = tile.depth[k];
      final_transmittance_[pixel] = tile.T[k];
      last_contributor_[pixel] = static_cast<uint32_t>(tile.last[k]);
    }
  });

  stats_ = RenderStats{};
  stats_.visible_gaussians = std::count(visible_.begin(), visible_.end(), uint8_t{1});
  stats_.tile_pairs = num_pairs;
  stats_.evaluations =
      std::accumulate(tile_evaluations.begin(), tile_evaluations.end(), int64_t{0});
  times.blend = Lap(&clock);
  stats_.forward = times;
}

template <typename S>
void BasicRasterizer<S>::Backward(const S* grad_image, const S* grad_alpha, const S* grad_depth,
                                  GaussianGradients* out) {
  const RasterCamera& camera = camera_;
  const GaussianInputs& gaussians = gaussians_;
  const int N = gaussians.count, C = gaussians.channels, W = camera.width, H = camera.height;
  const TileGrid grid(camera);
  const int tiles = grid.count();
  const uint32_t num_pairs = static_cast<uint32_t>(pair_gaussian_.size());
  const S* background = options_.background;
  auto clock = std::chrono::steady_clock::now();
  PhaseTimes& times = stats_.backward;
  times = PhaseTimes{};
  const BackwardInputs<S> inputs{grad_image, grad_depth != nullptr, W, H, C};
  const int fields = kPairFields + C;  // per pair: its gradients, then its channel gradients

  // Fills the records of tile t's pairs up to the last one some pixel blended (their count goes
  // to blended[t]; the pairs behind get no gradient).
  std::vector<uint32_t>& blended = scratch_.blended;
  blended.assign(static_cast<size_t>(tiles), 0);
  auto backward_tile = [&](int t, S* records) {
    const uint32_t begin = tile_ranges_[t], end = tile_ranges_[t + 1];
    if (begin == end) return;
    BackwardTile<S> tile;
    tile.x0 = (t % grid.cols) * kTile;
    tile.y0 = (t / grid.cols) * kTile;
    tile.width = std::min(kTile, W - tile.x0);
    tile.lanes.resize(static_cast<size_t>(C) * kTile);
    int32_t max_last = 0;
    for (int k = 0; k < kTilePixels; ++k) {
      const int x = tile.x0 + k % kTile, y = tile.y0 + k / kTile;
      const bool inside = x < W && y < H;
      const size_t pixel = static_cast<size_t>(y) * W + x;
      tile.last[k] = inside ? static_cast<int32_t>(last_contributor_[pixel]) : 0;
      max_last = std::max(max_last, tile.last[k]);
      tile.T[k] = inside ? final_transmittance_[pixel] : 1.0f;
      tile.g_depth[k] = inside && grad_depth ? grad_depth[pixel] : 0.0f;
      tile.rec_depth[k] = tile.rec_dot[k] = 0;
      S bg_dot = 0;
      if (background && inside)
        for (int c = 0; c < C; ++c)
          bg_dot += background[c] * grad_image[static_cast<size_t>(c) * W * H + pixel];
      tile.g_final[k] = (-bg_dot + (inside && grad_alpha ? grad_alpha[pixel] : S(0))) * tile.T[k];
    }
    blended[t] = static_cast<uint32_t>(max_last);
    // Back to front over the pairs that some pixel of the tile blended.
    for (uint32_t j = begin + max_last; j-- > begin;) {
      if (j >= begin + kPrefetch) {
        const uint32_t ahead = pair_gaussian_[j - kPrefetch];
        Prefetch(&projected_[static_cast<size_t>(ahead) * kFields],
                 gaussians.values + static_cast<size_t>(ahead) * C);
      }
      if ((pair_used_[j] & 0xffffu) == 0)
        continue;  // blended nothing: no record (the sums skip it)
      const uint32_t g = pair_gaussian_[j];
      const S* rec = &projected_[static_cast<size_t>(g) * kFields];
      PairGradients(rec, gaussians.values + static_cast<size_t>(g) * C,
                    Reach(rec, tile.x0, tile.y0), pair_used_[j],
                    static_cast<int32_t>(j - begin + 1), inputs, &tile,
                    records + static_cast<size_t>(j - begin) * fields);
    }
  };

  // Pair records are made for a window of consecutive tiles at a time (within a memory budget, at
  // least one tile), tiles in parallel, then added to per-Gaussian sums pair by pair in tile
  // order: the sums do not depend on the threads or the windows.
  constexpr size_t kWindowBytesPerPair = 40;
  const size_t window_pairs = std::max<size_t>(
      1, kWindowBytesPerPair * num_pairs / (static_cast<size_t>(fields) * sizeof(S)));
  HugeVector<S>& geometry = scratch_.geometry;
  HugeVector<S>& records = scratch_.pair_records;
  // The sums of the Gaussians in depth order are cleared by their first window, the others' are
  // neither read nor cleared (their value gradients are zeroed at the end).
  geometry.resize(static_cast<size_t>(N) * kPairFields);
  Scratch& w = scratch_;
  w.consumed.assign(static_cast<size_t>(w.sorted), 0);  // per sorted Gaussian: its pairs summed
  out->values.resize(static_cast<size_t>(N) * C);
  for (int t0 = 0; t0 < tiles;) {
    int t1 = t0 + 1;
    while (t1 < tiles && tile_ranges_[t1 + 1] - tile_ranges_[t0] <= window_pairs) ++t1;
    const uint32_t p0 = tile_ranges_[t0], p1 = tile_ranges_[t1];
    records.resize(static_cast<size_t>(p1 - p0) * fields);
    tbb::parallel_for(t0, t1, [&](int t) {
      backward_tile(t, records.data() + static_cast<size_t>(tile_ranges_[t] - p0) * fields);
    });
    times.blend += Lap(&clock);
    // Each Gaussian adds the records of its pairs in this window, in the order of its tile list
    // (= pair order), walked per binning block: the sums do not depend on the threads.
    tbb::parallel_for(0, w.blocks, [&](int b) {
      const uint32_t* tile_of = w.tiles_of_block[b].data();
      const uint32_t* pair_of = w.pairs_of_block[b].data();
      const uint32_t listed = static_cast<uint32_t>(w.tiles_of_block[b].size());
      uint32_t at = 0;  // the block's list position of Gaussian k's first pair
      const int k_end = std::min(w.sorted, (b + 1) * w.block_size);
      for (int k = b * w.block_size; k < k_end; ++k) {
        // The sums and records are scattered in memory: ask for those a few steps ahead.
        if (k + kPrefetch < k_end) {
          __builtin_prefetch(&geometry[static_cast<size_t>(w.order[k + kPrefetch]) * kPairFields]);
          __builtin_prefetch(&out->values[static_cast<size_t>(w.order[k + kPrefetch]) * C]);
        }
        const uint32_t end = at + w.tile_count[k];
        S* sums = &geometry[static_cast<size_t>(w.order[k]) * kPairFields];
        S* values = &out->values[static_cast<size_t>(w.order[k]) * C];
        if (t0 == 0) {
          std::fill_n(sums, kPairFields, S(0));
          std::fill_n(values, C, S(0));
        }
        uint32_t q = at + w.consumed[k];
        for (; q < end && pair_of[q] < p1; ++q) {
          if (q + 2 * kPrefetch < listed) {
            const uint32_t ahead = pair_of[q + 2 * kPrefetch];
            if (ahead >= p0 && ahead < p1)
              __builtin_prefetch(&records[static_cast<size_t>(ahead - p0) * fields]);
          }
          const uint32_t t = tile_of[q], j = pair_of[q];
          // Behind the tile's last blend, or blending no pixel: no record.
          if (j >= tile_ranges_[t] + blended[t] || (pair_used_[j] & 0xffffu) == 0) continue;
          const S* rec = &records[static_cast<size_t>(j - p0) * fields];
          for (int f = 0; f < kPairFields; ++f) sums[f] += rec[f];
          for (int c = 0; c < C; ++c) values[c] += rec[kPairFields + c];
        }
        w.consumed[k] = q - at;
        at = end;
      }
    });
    t0 = t1;
    times.sum += Lap(&clock);
  }

  // Every row is written below.
  out->means.resize(static_cast<size_t>(N) * 3);
  out->log_scales.resize(static_cast<size_t>(N) * 3);
  out->rotations.resize(static_cast<size_t>(N) * 4);
  out->opacity_logits.resize(static_cast<size_t>(N));
  out->mean2d_norm.resize(static_cast<size_t>(N));
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 256), [&](const tbb::blocked_range<int>& r) {
    constexpr int kBatch = 64;
    std::array<ProjectionGradient<S>, kBatch> batch;
    for (int i0 = r.begin(); i0 < r.end(); i0 += kBatch) {
      const int count = std::min(kBatch, r.end() - i0);
      for (int k = 0; k < count; ++k) {
        const int i = i0 + k;
        const S* p = &geometry[static_cast<size_t>(i) * kPairFields];
        ProjectionGradient<S>& pg = batch[k];
        pg.u = p[kGu];
        pg.v = p[kGv];
        pg.conic[0] = p[kGA];
        pg.conic[1] = p[kGB];
        pg.conic[2] = p[kGC];
        pg.opacity = p[kGOpacity];
        pg.depth = p[kGDepth];
        const S gx = pg.u * S(0.5 * W), gy = pg.v * S(0.5 * H);  // d pixel / d ndc = size / 2
        out->mean2d_norm[i] = visible_[i] ? std::sqrt(gx * gx + gy * gy) : S(0);
        if (!visible_[i]) std::fill_n(&out->values[static_cast<size_t>(i) * C], C, S(0));
      }
      ProjectBackwardBatch(camera, gaussians, i0, count, batch.data(), &visible_[i0],
                           out->means.data(), out->log_scales.data(), out->rotations.data(),
                           out->opacity_logits.data());
    }
  });

  times.project = Lap(&clock);
}

template <typename S>
void BasicRasterizer<S>::Contributions(BasicPixelContributions<S>* out) const {
  const RasterCamera& camera = camera_;
  const int W = camera.width, H = camera.height;
  const TileGrid grid(camera);
  const int tiles = grid.count();
  struct Entry {
    uint16_t pixel;  // in the tile
    uint32_t gaussian;
    S weight;
  };
  // Per tile, its entries ordered by pixel, then front to back (a counting sort by pixel).
  std::vector<std::vector<Entry>> by_tile(tiles);
  tbb::parallel_for(0, tiles, [&](int t) {
    const int x0 = (t % grid.cols) * kTile, y0 = (t / grid.cols) * kTile;
    std::array<S, kTilePixels> T;
    std::array<int32_t, kTilePixels> last, done;
    for (int k = 0; k < kTilePixels; ++k) {
      T[k] = 1;
      last[k] = 0;
      done[k] = x0 + k % kTile >= W || y0 + k / kTile >= H;
    }
    std::vector<Entry> entries;
    S w[kTile];
    for (uint32_t j = tile_ranges_[t]; j < tile_ranges_[t + 1]; ++j) {
      const uint32_t g = pair_gaussian_[j];
      const S* rec = &projected_[static_cast<size_t>(g) * kFields];
      const SubRect box = Reach(rec, x0, y0);
      if (box.empty()) continue;
      int32_t stopped = 0;
      for (int ly = box.y0; ly <= box.y1; ++ly) {
        const S dy = (static_cast<S>(y0 + ly) + 0.5f) - rec[kV];
        const int at = ly * kTile + box.x0;
        if (BlendRow(x0 + box.x0, x0 + box.x1 + 1, dy, rec[kU], rec[kA], rec[kB], rec[kC],
                     rec[kOpacity], static_cast<int32_t>(j - tile_ranges_[t] + 1), &T[at], w,
                     &last[at], &done[at], &stopped) == 0)
          continue;
        for (int i = 0; i <= box.x1 - box.x0; ++i)
          if (w[i] > 0) entries.push_back({static_cast<uint16_t>(at + i), g, w[i]});
      }
    }
    std::array<uint32_t, kTilePixels + 1> start{};
    for (const Entry& e : entries) ++start[e.pixel + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<Entry>& sorted = by_tile[t];
    sorted.resize(entries.size());
    for (const Entry& e : entries) sorted[start[e.pixel]++] = e;
  });

  out->width = W;
  out->height = H;
  out->offsets.assign(static_cast<size_t>(W) * H + 1, 0);
  for (int t = 0; t < tiles; ++t)
    for (const Entry& e : by_tile[t]) {
      const int x = (t % grid.cols) * kTile + e.pixel % kTile,
                y = (t / grid.cols) * kTile + e.pixel / kTile;
      ++out->offsets[static_cast<size_t>(y) * W + x + 1];
    }
  std::partial_sum(out->offsets.begin(), out->offsets.end(), out->offsets.begin());
  out->gaussian.resize(out->offsets.back());
  out->weight.resize(out->offsets.back());
  tbb::parallel_for(0, tiles, [&](int t) {
    const std::vector<Entry>& entries = by_tile[t];
    for (size_t k = 0; k < entries.size();) {
      const int local = entries[k].pixel;
      const int x = (t % grid.cols) * kTile + local % kTile,
                y = (t / grid.cols) * kTile + local / kTile;
      uint64_t at = out->offsets[static_cast<size_t>(y) * W + x];
      for (; k < entries.size() && entries[k].pixel == local; ++k, ++at) {
        out->gaussian[at] = entries[k].gaussian;
        out->weight[at] = entries[k].weight;
      }
    }
  });
}

template class BasicRasterizer<float>;
template class BasicRasterizer<double>;

}  // namespace sg::raster
