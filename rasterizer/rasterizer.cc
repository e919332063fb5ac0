#include "rasterizer/rasterizer.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <cstring>
#include <stdexcept>

#include "rasterizer/blend_math.h"
#include "rasterizer/projection.h"

namespace sg::raster {
namespace {

constexpr int kTile = 16;  // BasicRasterizer<S>::kTileSize
constexpr int kTilePixels = kTile * kTile;
// Per-Gaussian record of the forward kept for the per-tile passes.
enum Field { kU, kV, kA, kB, kC, kOpacity, kDepth, kHalfWidth, kHalfHeight, kFields };

// The pixels of a tile (local columns and rows, inclusive) that a Gaussian's extent reaches.
struct SubRect {
  int x0, x1, y0, y1;
  bool empty() const { return x0 > x1 || y0 > y1; }
};
template <typename S>
inline SubRect Reach(const S* rec, int tile_x0, int tile_y0) {
  auto lo = [](S edge, int origin) {
    return static_cast<int>(std::clamp<S>(std::ceil(edge - S(0.5)) - origin, S(0), S(kTile)));
  };
  auto hi = [](S edge, int origin) {
    return static_cast<int>(std::clamp<S>(std::floor(edge - S(0.5)) - origin, S(-1), S(kTile - 1)));
  };
  return {lo(rec[kU] - rec[kHalfWidth], tile_x0), hi(rec[kU] + rec[kHalfWidth], tile_x0),
          lo(rec[kV] - rec[kHalfHeight], tile_y0), hi(rec[kV] + rec[kHalfHeight], tile_y0)};
}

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
// A x² + 2 B x y + C y² of a positive definite conic.
template <typename S>
S MinQuadratic(S A, S B, S C, S x0, S x1, S y0, S y1) {
  if (x0 <= 0 && 0 <= x1 && y0 <= 0 && 0 <= y1) return 0;
  auto q = [&](S x, S y) { return A * x * x + 2 * B * x * y + C * y * y; };
  S best = std::numeric_limits<S>::infinity();
  for (S x : {x0, x1}) best = std::min(best, q(x, std::clamp(-B * x / C, y0, y1)));
  for (S y : {y0, y1}) best = std::min(best, q(std::clamp(-B * y / A, x0, x1), y));
  return best;
}

// Blends one Gaussian into pixels [x_begin, x_end) of one image row (pixel columns x, stored at
// T[x - x_begin] ...): the scalar form, used in double precision.
// Returns the number of pixels blended; adds the pixels that stopped to *stopped.
template <typename S>
inline int32_t BlendRow(int x_begin, int x_end, S dy, S u, S A, S B, S C,
                        S opacity, int32_t rank, S* __restrict T, S* __restrict w,
                        int32_t* __restrict last, int32_t* __restrict done, int32_t* stopped) {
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
// outside the pair's box masked off keep the per-pair bookkeeping small.
using vf = float __attribute__((vector_size(4 * kTile)));
using vi = int32_t __attribute__((vector_size(4 * kTile)));
using v8f = float __attribute__((vector_size(32)));
using v4f = float __attribute__((vector_size(16)));
constexpr vi kColumns = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
static_assert(kTile == 16, "kColumns lists one lane per tile column");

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

// Lanes set in a mask.
inline int Count(vi m) {
#if defined(__AVX512F__)
  const __m512i x = Load<__m512i>(&m);
  return __builtin_popcount(_mm512_test_epi32_mask(x, x));
#else
  int n = 0;
  for (int l = 0; l < kTile; ++l) n += m[l] != 0;
  return n;
#endif
}
inline bool Any(vi m) {
#if defined(__AVX512F__)
  const __m512i x = Load<__m512i>(&m);
  return _mm512_test_epi32_mask(x, x) != 0;
#else
  return Count(m) > 0;
#endif
}

// Lane sum in a fixed order (halves, then quarters, then pairs).
inline float Sum(vf v) {
  const char* bytes = reinterpret_cast<const char*>(&v);
  const v8f s8 = Load<v8f>(bytes) + Load<v8f>(bytes + sizeof(v8f));
  const char* half = reinterpret_cast<const char*>(&s8);
  const v4f s4 = Load<v4f>(half) + Load<v4f>(half + sizeof(v4f));
  return (s4[0] + s4[2]) + (s4[1] + s4[3]);
}

inline vf FastExpV(vf x) {
  return FastExpOf(x, [](vf n) { return __builtin_convertvector(n, vi); });
}

// Pixel centres of the columns of a tile starting at image column x0, minus the mean.
inline vf ColumnOffsets(int x0, float u) { return (__builtin_convertvector(kColumns + x0, vf) + 0.5f) - u; }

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
             ForwardTile<S>* tile) {
  int32_t stopped = 0;
  const int n = box.x1 - box.x0 + 1;
  for (int ly = box.y0; ly <= box.y1; ++ly) {
    const S dy = (static_cast<S>(tile->y0 + ly) + 0.5f) - rec[kV];
    const int at = ly * kTile + box.x0;
    S w[kTile];
    const int blended = BlendRow(tile->x0 + box.x0, tile->x0 + box.x1 + 1, dy, rec[kU], rec[kA], rec[kB],
                                 rec[kC], rec[kOpacity], rank, &tile->T[at], w, &tile->last[at],
                                 &tile->done[at], &stopped);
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
// backward's recomputation of each alpha agrees bit for bit.
int BlendBox(const float* rec, const float* values, bool depth, const SubRect& box, int32_t rank,
             ForwardTile<float>* tile) {
  const vi valid = (kColumns >= box.x0) & (kColumns <= box.x1);
  const float A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity];
  const vf dx = ColumnOffsets(tile->x0, rec[kU]);
  const vf Adxdx = A * dx * dx, Bdx = B * dx;
  int stopped = 0;
  for (int ly = box.y0; ly <= box.y1; ++ly) {
    const int row = ly * kTile;
    const float dy = (static_cast<float>(tile->y0 + ly) + 0.5f) - rec[kV];
    const vf power = -0.5f * (Adxdx + Cc * dy * dy) - Bdx * dy;
    const vf raw = opacity * FastExpV(power);
    const vf alpha = raw < kMaxAlpha ? raw : vf{} + kMaxAlpha;
    vf T = Load<vf>(&tile->T[row]);
    vi done = Load<vi>(&tile->done[row]);
    const vi live = valid & (done == 0) & (power <= 0) & (alpha >= kMinAlpha);
    const vf next_T = T * (1 - alpha);
    const vi stop = live & (next_T < kMinTransmittance);
    const vi use = live & ~stop;
    if (Any(stop)) {
      stopped += Count(stop);
      Store(&tile->done[row], done | (stop & 1));
    }
    if (!Any(use)) continue;
    const vf w = use ? alpha * T : vf{};
    Store(&tile->T[row], use ? next_T : T);
    Store(&tile->last[row], use ? vi{} + rank : Load<vi>(&tile->last[row]));
    // The weights stay in registers: channel accumulation fused into the row pass.
    float* acc = &tile->acc[row];
    for (int c = 0; c < tile->channels; ++c, acc += kTilePixels) Store(acc, Load<vf>(acc) + values[c] * w);
    if (depth) Store(&tile->depth[row], Load<vf>(&tile->depth[row]) + rec[kDepth] * w);
  }
  return stopped;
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

// Gradients of one Gaussian-tile pair, added to `grads`.
enum PairField { kGu, kGv, kGA, kGB, kGC, kGOpacity, kGDepth, kPairFields };

// The scalar form, used in double precision: per pixel of the box that blended the Gaussian, undo
// its blend (T), then chain the pixel's upstream gradients to alpha and on to the 2D mean, conic
// and opacity; channel gradients follow the grads' kPairFields entries.
template <typename S>
void PairGradients(const S* rec, const S* values, const SubRect& box, int32_t rank,
                   const BackwardInputs<S>& in, BackwardTile<S>* tile, S* grads) {
  const size_t plane = static_cast<size_t>(in.W) * in.H;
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

// Columns [0, n) of an image row; the lanes past the image's right edge read zero.
inline vf LoadImageRow(const float* p, int n) {
  if (n == kTile) return Load<vf>(p);
  vf v{};
  std::memcpy(&v, p, n * sizeof(float));
  return v;
}

// The float form: the scalar form's arithmetic a tile row at a time; lane sums are reduced once
// per pair, in a fixed order.
void PairGradients(const float* rec, const float* values, const SubRect& box, int32_t rank,
                   const BackwardInputs<float>& in, BackwardTile<float>* tile, float* grads) {
  const size_t plane = static_cast<size_t>(in.W) * in.H;
  const vi valid = (kColumns >= box.x0) & (kColumns <= box.x1);
  const float A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity], depth = rec[kDepth];
  const vf dx = ColumnOffsets(tile->x0, rec[kU]);
  const vf Adxdx = A * dx * dx, Bdx = B * dx;
  vf acc_u{}, acc_v{}, acc_A{}, acc_B{}, acc_C{}, acc_o{}, acc_d{};
  float* lanes = tile->lanes.data();
  std::fill(tile->lanes.begin(), tile->lanes.end(), 0.0f);
  for (int ly = box.y0; ly <= box.y1; ++ly) {
    const int row = ly * kTile;
    const vi live = valid & (rank <= Load<vi>(&tile->last[row]));
    if (!Any(live)) continue;
    const float dy = (static_cast<float>(tile->y0 + ly) + 0.5f) - rec[kV];
    const vf power = -0.5f * (Adxdx + Cc * dy * dy) - Bdx * dy;
    const vf G = FastExpV(power);
    const vf raw = opacity * G;
    const vf alpha = raw < kMaxAlpha ? raw : vf{} + kMaxAlpha;
    const vi m = live & (power <= 0) & (alpha >= kMinAlpha);
    if (!Any(m)) continue;
    const vf inv = 1 / (1 - alpha);  // one division for the two uses below
    vf T = Load<vf>(&tile->T[row]);
    T = m ? T * inv : T;
    Store(&tile->T[row], T);
    const vf w = alpha * T;
    const float* gp = in.grad_image + static_cast<size_t>(tile->y0 + ly) * in.W + tile->x0;
    vf vg{};
    for (int c = 0; c < in.channels; ++c) {
      const vf g = LoadImageRow(gp + c * plane, tile->width);
      Store(lanes + c * kTile, Load<vf>(lanes + c * kTile) + (m ? w * g : vf{}));
      vg += values[c] * g;
    }
    const vf rd = Load<vf>(&tile->rec_dot[row]);
    vf d_alpha = (vg - rd) * T;
    Store(&tile->rec_dot[row], m ? alpha * vg + (1 - alpha) * rd : rd);
    d_alpha += Load<vf>(&tile->g_final[row]) * inv;
    if (in.depth) {
      const vf gd = Load<vf>(&tile->g_depth[row]), rdep = Load<vf>(&tile->rec_depth[row]);
      d_alpha += (depth - rdep) * T * gd;
      Store(&tile->rec_depth[row], m ? alpha * depth + (1 - alpha) * rdep : rdep);
      acc_d += m ? w * gd : vf{};
    }
    const vi mg = m & (raw <= kMaxAlpha);  // clamped alphas do not move
    const vf dyv = vf{} + dy;
    const vf d_power = G * (opacity * d_alpha);
    acc_o += mg ? G * d_alpha : vf{};
    acc_u += mg ? d_power * (A * dx + B * dyv) : vf{};
    acc_v += mg ? d_power * (Cc * dyv + Bdx) : vf{};
    acc_A += mg ? d_power * (-0.5f * dx * dx) : vf{};
    acc_B += mg ? d_power * (-dx * dyv) : vf{};
    acc_C += mg ? d_power * (-0.5f * dyv * dyv) : vf{};
  }
  grads[kGu] += Sum(acc_u);
  grads[kGv] += Sum(acc_v);
  grads[kGA] += Sum(acc_A);
  grads[kGB] += Sum(acc_B);
  grads[kGC] += Sum(acc_C);
  grads[kGOpacity] += Sum(acc_o);
  grads[kGDepth] += Sum(acc_d);
  for (int c = 0; c < in.channels; ++c) grads[kPairFields + c] += Sum(Load<vf>(lanes + c * kTile));
}

struct TileGrid {
  int cols, rows;
  explicit TileGrid(const RasterCamera& c)
      : cols((c.width + kTile - 1) / kTile), rows((c.height + kTile - 1) / kTile) {}
  int count() const { return cols * rows; }
};

// Calls f(tile) for every tile whose pixel centres the Gaussian can reach with alpha >= 1/255.
template <typename S, typename F>
void ForEachTile(const Projection<S>& p, const TileGrid& grid, const RasterCamera& cam, F&& f) {
  // Pixel centres i + 0.5 within the extent's bounding box (clamped before the integer cast, as
  // footprints can be huge).
  auto first = [](S lo, int n) { return static_cast<int>(std::clamp<S>(std::ceil(lo - S(0.5)), S(0), S(n))); };
  auto last = [](S hi, int n) { return static_cast<int>(std::clamp<S>(std::floor(hi - S(0.5)), S(-1), S(n - 1))); };
  const int x_lo = first(p.u - p.half_width, cam.width), x_hi = last(p.u + p.half_width, cam.width);
  const int y_lo = first(p.v - p.half_height, cam.height), y_hi = last(p.v + p.half_height, cam.height);
  if (x_lo > x_hi || y_lo > y_hi) return;
  for (int ty = y_lo / kTile; ty <= y_hi / kTile; ++ty) {
    for (int tx = x_lo / kTile; tx <= x_hi / kTile; ++tx) {
      // Exact ellipse-rectangle test over the tile's pixel centres.
      const S x0 = std::max(tx * kTile, x_lo) + 0.5f - p.u;
      const S x1 = std::min(tx * kTile + kTile - 1, x_hi) + 0.5f - p.u;
      const S y0 = std::max(ty * kTile, y_lo) + 0.5f - p.v;
      const S y1 = std::min(ty * kTile + kTile - 1, y_hi) + 0.5f - p.v;
      if (MinQuadratic(p.conic[0], p.conic[1], p.conic[2], x0, x1, y0, y1) <= p.extent2)
        f(ty * grid.cols + tx);
    }
  }
}

// Orders Gaussian indices by the float value of their depth, stably: an LSD radix sort on the
// float's bits mapped to unsigned integers of the same order.
template <typename S>
void SortByDepth(const std::vector<Projection<S>>& projections, std::vector<uint32_t>* order) {
  const size_t n = order->size();
  std::vector<uint32_t> keys(n), next(n), next_keys(n);
  for (size_t k = 0; k < n; ++k) {
    const float depth = static_cast<float>(projections[(*order)[k]].depth);
    uint32_t bits;
    std::memcpy(&bits, &depth, sizeof(bits));
    keys[k] = bits & 0x80000000u ? ~bits : bits | 0x80000000u;
  }
  for (int shift = 0; shift < 32; shift += 8) {
    std::array<uint32_t, 257> start{};
    for (uint32_t key : keys) ++start[((key >> shift) & 0xff) + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    for (size_t k = 0; k < n; ++k) {
      const uint32_t at = start[(keys[k] >> shift) & 0xff]++;
      next[at] = (*order)[k];
      next_keys[at] = keys[k];
    }
    order->swap(next);
    keys.swap(next_keys);
  }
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

  // 1. Project every Gaussian (independent, parallel).
  std::vector<Projection<S>> projections(static_cast<size_t>(N));
  projected_.assign(static_cast<size_t>(N) * kFields, 0.0f);
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 1024), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      Projection<S>& p = projections[i];
      p = Project(camera, gaussians, i);
      S* rec = &projected_[static_cast<size_t>(i) * kFields];
      rec[kU] = p.u;
      rec[kV] = p.v;
      rec[kA] = p.conic[0];
      rec[kB] = p.conic[1];
      rec[kC] = p.conic[2];
      rec[kOpacity] = p.visible ? p.opacity : 0.0f;
      rec[kDepth] = p.depth;
      rec[kHalfWidth] = p.half_width;
      rec[kHalfHeight] = p.half_height;
    }
  });

  // 2. Bin into tiles. The visible Gaussians are put in depth order once (a stable radix sort of
  // the float depth: ties keep the index order, as in the reference renderer), then split into
  // fixed blocks (independent of the thread count) that count their pairs per tile, so that they
  // can scatter them in parallel, without atomics, each tile's list coming out in depth order.
  const int tiles = grid.count();
  std::vector<uint32_t> order;
  for (int i = 0; i < N; ++i)
    if (projections[i].visible) order.push_back(static_cast<uint32_t>(i));
  SortByDepth(projections, &order);
  const int sorted = static_cast<int>(order.size());
  std::vector<Projection<S>> by_depth(order.size());  // so that the passes below stream
  tbb::parallel_for(0, sorted, [&](int k) { by_depth[k] = projections[order[k]]; });
  const int block_size = std::max(1024, (sorted + 63) / 64);
  const int blocks = (sorted + block_size - 1) / block_size;
  std::vector<uint32_t> block_tile(static_cast<size_t>(blocks) * tiles, 0);  // pairs, then cursors
  visible_.assign(static_cast<size_t>(N), 0);
  auto for_blocks = [&](auto&& f) {
    tbb::parallel_for(0, blocks, [&](int b) {
      for (int k = b * block_size; k < std::min(sorted, (b + 1) * block_size); ++k)
        f(&block_tile[static_cast<size_t>(b) * tiles], k);
    });
  };
  for_blocks([&](uint32_t* per_tile, int k) {
    ForEachTile(by_depth[k], grid, camera, [&](int t) {
      visible_[order[k]] = 1;
      ++per_tile[t];
    });
  });
  tile_ranges_.assign(static_cast<size_t>(tiles) + 1, 0);
  uint32_t num_pairs = 0;
  for (int t = 0; t < tiles; ++t) {
    for (int b = 0; b < blocks; ++b) {
      uint32_t& slot = block_tile[static_cast<size_t>(b) * tiles + t];
      const uint32_t n = slot;
      slot = num_pairs;
      num_pairs += n;
    }
    tile_ranges_[t + 1] = num_pairs;
  }
  pair_gaussian_.resize(num_pairs);
  for_blocks([&](uint32_t* cursor, int k) {
    ForEachTile(by_depth[k], grid, camera, [&](int t) { pair_gaussian_[cursor[t]++] = order[k]; });
  });

  // 3. Blend front to back, tile by tile (each tile writes only its own pixels).
  output->image.assign(static_cast<size_t>(C) * W * H, 0.0f);
  output->alpha.assign(static_cast<size_t>(W) * H, 0.0f);
  output->depth.assign(options.depth ? static_cast<size_t>(W) * H : 0, 0.0f);
  final_transmittance_.assign(static_cast<size_t>(W) * H, 1.0f);
  last_contributor_.assign(static_cast<size_t>(W) * H, 0);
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
    for (uint32_t j = tile_ranges_[t]; j < tile_ranges_[t + 1] && active > 0; ++j) {
      if (j + kPrefetch < tile_ranges_[t + 1]) {
        const uint32_t ahead = pair_gaussian_[j + kPrefetch];
        Prefetch(&projected_[static_cast<size_t>(ahead) * kFields], gaussians.values + static_cast<size_t>(ahead) * C);
      }
      const uint32_t g = pair_gaussian_[j];
      const S* rec = &projected_[static_cast<size_t>(g) * kFields];
      const SubRect box = Reach(rec, tile.x0, tile.y0);
      if (box.empty()) continue;
      evaluations += (box.x1 - box.x0 + 1) * (box.y1 - box.y0 + 1);
      active -= BlendBox(rec, gaussians.values + static_cast<size_t>(g) * C, options.depth, box,
                         static_cast<int32_t>(j - tile_ranges_[t] + 1), &tile);
    }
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
  stats_.evaluations = std::accumulate(tile_evaluations.begin(), tile_evaluations.end(), int64_t{0});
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
  const BackwardInputs<S> inputs{grad_image, grad_depth != nullptr, W, H, C};
  const int fields = kPairFields + C;  // per pair: its gradients, then its channel gradients

  // Fills the records of tile t's pairs up to the last one some pixel blended (their count goes
  // to blended[t]; the pairs behind get no gradient).
  std::vector<uint32_t> blended(tiles, 0);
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
        for (int c = 0; c < C; ++c) bg_dot += background[c] * grad_image[static_cast<size_t>(c) * W * H + pixel];
      tile.g_final[k] = (-bg_dot + (inside && grad_alpha ? grad_alpha[pixel] : S(0))) * tile.T[k];
    }
    blended[t] = static_cast<uint32_t>(max_last);
    std::fill(records, records + static_cast<size_t>(max_last) * fields, S(0));
    // Back to front over the pairs that some pixel of the tile blended.
    for (uint32_t j = begin + max_last; j-- > begin;) {
      if (j >= begin + kPrefetch) {
        const uint32_t ahead = pair_gaussian_[j - kPrefetch];
        Prefetch(&projected_[static_cast<size_t>(ahead) * kFields], gaussians.values + static_cast<size_t>(ahead) * C);
      }
      const uint32_t g = pair_gaussian_[j];
      const S* rec = &projected_[static_cast<size_t>(g) * kFields];
      PairGradients(rec, gaussians.values + static_cast<size_t>(g) * C, Reach(rec, tile.x0, tile.y0),
                    static_cast<int32_t>(j - begin + 1), inputs, &tile,
                    records + static_cast<size_t>(j - begin) * fields);
    }
  };

  // Pair records are made for a window of consecutive tiles at a time (within a memory budget, at
  // least one tile), tiles in parallel, then added to per-Gaussian sums pair by pair in tile
  // order: the sums do not depend on the threads or the windows.
  constexpr size_t kWindowBytesPerPair = 40;
  const size_t window_pairs =
      std::max<size_t>(1, kWindowBytesPerPair * num_pairs / (static_cast<size_t>(fields) * sizeof(S)));
  std::vector<S> geometry(static_cast<size_t>(N) * kPairFields, 0.0f), records;
  out->values.assign(static_cast<size_t>(N) * C, 0.0f);
  for (int t0 = 0; t0 < tiles;) {
    int t1 = t0 + 1;
    while (t1 < tiles && tile_ranges_[t1 + 1] - tile_ranges_[t0] <= window_pairs) ++t1;
    const uint32_t p0 = tile_ranges_[t0], p1 = tile_ranges_[t1];
    records.resize(static_cast<size_t>(p1 - p0) * fields);
    tbb::parallel_for(t0, t1, [&](int t) {
      backward_tile(t, records.data() + static_cast<size_t>(tile_ranges_[t] - p0) * fields);
    });
    // Streaming through the records in pair order; parts own index ranges of Gaussians, so any
    // number of parts gives the same sums.
    const int parts = std::max(1, tbb::this_task_arena::max_concurrency());
    tbb::parallel_for(0, parts, [&](int part) {
      const uint32_t g0 = static_cast<uint32_t>(int64_t{N} * part / parts);
      const uint32_t g1 = static_cast<uint32_t>(int64_t{N} * (part + 1) / parts);
      for (int t = t0; t < t1; ++t)
        for (uint32_t j = tile_ranges_[t]; j < tile_ranges_[t] + blended[t]; ++j) {
          const uint32_t g = pair_gaussian_[j];
          if (g < g0 || g >= g1) continue;
          const S* rec = &records[static_cast<size_t>(j - p0) * fields];
          S* sums = &geometry[static_cast<size_t>(g) * kPairFields];
          for (int f = 0; f < kPairFields; ++f) sums[f] += rec[f];
          S* values = &out->values[static_cast<size_t>(g) * C];
          for (int c = 0; c < C; ++c) values[c] += rec[kPairFields + c];
        }
    });
    t0 = t1;
  }

  out->means.assign(static_cast<size_t>(N) * 3, 0.0f);
  out->log_scales.assign(static_cast<size_t>(N) * 3, 0.0f);
  out->rotations.assign(static_cast<size_t>(N) * 4, 0.0f);
  out->opacity_logits.assign(static_cast<size_t>(N), 0.0f);
  out->mean2d_norm.assign(static_cast<size_t>(N), 0.0f);
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 256), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      if (!visible_[i]) continue;
      const S* p = &geometry[static_cast<size_t>(i) * kPairFields];
      ProjectionGradient<S> pg;
      pg.u = p[kGu];
      pg.v = p[kGv];
      pg.conic[0] = p[kGA];
      pg.conic[1] = p[kGB];
      pg.conic[2] = p[kGC];
      pg.opacity = p[kGOpacity];
      pg.depth = p[kGDepth];
      const S gx = pg.u * S(0.5 * W), gy = pg.v * S(0.5 * H);  // d pixel / d ndc = size / 2
      out->mean2d_norm[i] = std::sqrt(gx * gx + gy * gy);
      ProjectBackward(camera, gaussians, i, pg, &out->means[3 * i], &out->log_scales[3 * i],
                      &out->rotations[4 * i], &out->opacity_logits[i]);
    }
  });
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
        if (BlendRow(x0 + box.x0, x0 + box.x1 + 1, dy, rec[kU], rec[kA], rec[kB], rec[kC], rec[kOpacity],
                     static_cast<int32_t>(j - tile_ranges_[t] + 1), &T[at], w, &last[at], &done[at], &stopped) == 0)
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
      const int x = (t % grid.cols) * kTile + e.pixel % kTile, y = (t / grid.cols) * kTile + e.pixel / kTile;
      ++out->offsets[static_cast<size_t>(y) * W + x + 1];
    }
  std::partial_sum(out->offsets.begin(), out->offsets.end(), out->offsets.begin());
  out->gaussian.resize(out->offsets.back());
  out->weight.resize(out->offsets.back());
  tbb::parallel_for(0, tiles, [&](int t) {
    const std::vector<Entry>& entries = by_tile[t];
    for (size_t k = 0; k < entries.size();) {
      const int local = entries[k].pixel;
      const int x = (t % grid.cols) * kTile + local % kTile, y = (t / grid.cols) * kTile + local / kTile;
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
