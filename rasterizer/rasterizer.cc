#include "rasterizer/rasterizer.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <cstring>
#include <stdexcept>
#include <type_traits>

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

// The float blend of one tile row with SIMD (GCC vector extensions, 8 lanes; GCC 12 does not
// vectorise BlendRow itself). Same operations in the same order as BlendRow and FastExp, so the
// backward's scalar recomputation of each alpha agrees. Lanes cover whole 8-pixel halves of the
// tile row, those outside [col_begin, col_end] masked off, so nothing past the row is touched.
using v8f = float __attribute__((vector_size(32)));
using v8i = int32_t __attribute__((vector_size(32)));

inline v8f FastExp8(v8f x) {
  return FastExpOf(x, [](v8f n) { return __builtin_convertvector(n, v8i); });
}

inline float Sum8(v8f v) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

inline int32_t BlendTileRow(int tile_x0, int col_begin, int col_end, float dy, float u, float A,
                            float B, float C, float opacity, int32_t rank, float* T, float* w,
                            int32_t* last, int32_t* done, int32_t* stopped) {
  v8i blended{}, stops{};
  for (int chunk = col_begin / 8; chunk <= col_end / 8; ++chunk) {
    const int c0 = 8 * chunk;
    const v8i col = v8i{0, 1, 2, 3, 4, 5, 6, 7} + c0;
    const v8i valid = (col >= col_begin) & (col <= col_end);
    v8f Tv, wv;
    v8i lastv, donev;
    std::memcpy(&Tv, T + c0, sizeof(Tv));
    std::memcpy(&lastv, last + c0, sizeof(lastv));
    std::memcpy(&donev, done + c0, sizeof(donev));
    const v8f dx = (__builtin_convertvector(col + tile_x0, v8f) + 0.5f) - u;
    const v8f power = -0.5f * (A * dx * dx + C * dy * dy) - B * dx * dy;
    const v8f raw = opacity * FastExp8(power);
    const v8f alpha = raw < kMaxAlpha ? raw : v8f{} + kMaxAlpha;
    const v8i live = valid & (donev == 0) & (power <= 0) & (alpha >= kMinAlpha);
    const v8f next_T = Tv * (1 - alpha);
    const v8i stop = live & (next_T < kMinTransmittance);
    const v8i use = live & ~stop;
    wv = use ? alpha * Tv : v8f{};
    Tv = use ? next_T : Tv;
    lastv = use ? v8i{} + rank : lastv;
    donev = donev | (stop & 1);
    blended -= use;
    stops -= stop;
    std::memcpy(T + c0, &Tv, sizeof(Tv));
    std::memcpy(w + c0, &wv, sizeof(wv));
    std::memcpy(last + c0, &lastv, sizeof(lastv));
    std::memcpy(done + c0, &donev, sizeof(donev));
  }
  int32_t b = 0, s = 0;
  for (int l = 0; l < 8; ++l) b += blended[l], s += stops[l];
  *stopped += s;
  return b;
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

  // 2. Bin into tiles: counts per Gaussian, offsets, pairs in Gaussian order, then a stable
  // counting sort by tile and a depth sort within each tile (ties by index): deterministic.
  std::vector<uint32_t> counts(static_cast<size_t>(N) + 1, 0);
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 1024), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      if (!projections[i].visible) continue;
      uint32_t n = 0;
      ForEachTile(projections[i], grid, camera, [&](int) { ++n; });
      counts[i + 1] = n;
    }
  });
  std::partial_sum(counts.begin(), counts.end(), counts.begin());
  const uint32_t num_pairs = counts[N];
  std::vector<uint32_t> pair_tile(num_pairs);
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 1024), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      if (!projections[i].visible) continue;
      uint32_t at = counts[i];
      ForEachTile(projections[i], grid, camera, [&](int t) { pair_tile[at++] = static_cast<uint32_t>(t); });
    }
  });
  tile_ranges_.assign(static_cast<size_t>(grid.count()) + 1, 0);
  for (uint32_t k = 0; k < num_pairs; ++k) ++tile_ranges_[pair_tile[k] + 1];
  std::partial_sum(tile_ranges_.begin(), tile_ranges_.end(), tile_ranges_.begin());
  pair_gaussian_.resize(num_pairs);
  {
    std::vector<uint32_t> fill(tile_ranges_.begin(), tile_ranges_.end() - 1);
    for (int i = 0; i < N; ++i)
      for (uint32_t k = counts[i]; k < counts[i + 1]; ++k) pair_gaussian_[fill[pair_tile[k]]++] = i;
  }
  tbb::parallel_for(0, grid.count(), [&](int t) {
    std::stable_sort(pair_gaussian_.begin() + tile_ranges_[t], pair_gaussian_.begin() + tile_ranges_[t + 1],
                     [&](uint32_t a, uint32_t b) { return projections[a].depth < projections[b].depth; });
  });

  // 3. Blend front to back, tile by tile (each tile writes only its own pixels).
  output->image.assign(static_cast<size_t>(C) * W * H, 0.0f);
  output->alpha.assign(static_cast<size_t>(W) * H, 0.0f);
  output->depth.assign(options.depth ? static_cast<size_t>(W) * H : 0, 0.0f);
  final_transmittance_.assign(static_cast<size_t>(W) * H, 1.0f);
  last_contributor_.assign(static_cast<size_t>(W) * H, 0);
  std::vector<int64_t> tile_evaluations(grid.count(), 0);
  tbb::parallel_for(0, grid.count(), [&](int t) {
    const int x0 = (t % grid.cols) * kTile, y0 = (t / grid.cols) * kTile;
    // Per pixel of the tile: transmittance, blend weight of the current Gaussian, index past the
    // last Gaussian blended, and a stop flag (int, so the pixel loop vectorises).
    alignas(64) std::array<S, kTilePixels> T, weight, depth_acc{};
    alignas(64) std::array<int32_t, kTilePixels> last{}, done;
    std::vector<S> acc(static_cast<size_t>(C) * kTilePixels, 0.0f);
    int active = 0;
    for (int k = 0; k < kTilePixels; ++k) {
      T[k] = 1.0f;
      weight[k] = 0.0f;
      done[k] = x0 + k % kTile >= W || y0 + k / kTile >= H;
      active += !done[k];
    }
    int64_t evaluations = 0;
    for (uint32_t j = tile_ranges_[t]; j < tile_ranges_[t + 1] && active > 0; ++j) {
      const uint32_t g = pair_gaussian_[j];
      const S* rec = &projected_[static_cast<size_t>(g) * kFields];
      const SubRect box = Reach(rec, x0, y0);
      if (box.empty()) continue;
      const S A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity];
      const int32_t rank = static_cast<int32_t>(j - tile_ranges_[t] + 1);
      int32_t blended = 0, stopped = 0;
      for (int ly = box.y0; ly <= box.y1; ++ly) {
        const S dy = (static_cast<S>(y0 + ly) + 0.5f) - rec[kV];
        if constexpr (std::is_same_v<S, float>) {
          const int row = ly * kTile;
          blended += BlendTileRow(x0, box.x0, box.x1, dy, rec[kU], A, B, Cc, opacity, rank,
                                  &T[row], &weight[row], &last[row], &done[row], &stopped);
        } else {
          const int at = ly * kTile + box.x0;
          blended += BlendRow(x0 + box.x0, x0 + box.x1 + 1, dy, rec[kU], A, B, Cc, opacity, rank,
                              &T[at], &weight[at], &last[at], &done[at], &stopped);
        }
      }
      evaluations += (box.x1 - box.x0 + 1) * (box.y1 - box.y0 + 1);
      active -= stopped;
      if (blended == 0) continue;
      const S* values = gaussians.values + static_cast<size_t>(g) * C;
      for (int c = 0; c < C; ++c) {
        S* a = &acc[static_cast<size_t>(c) * kTilePixels];
        const S value = values[c];
        for (int ly = box.y0; ly <= box.y1; ++ly)
          for (int lx = box.x0; lx <= box.x1; ++lx) a[ly * kTile + lx] += value * weight[ly * kTile + lx];
      }
      if (options.depth)
        for (int ly = box.y0; ly <= box.y1; ++ly)
          for (int lx = box.x0; lx <= box.x1; ++lx)
            depth_acc[ly * kTile + lx] += rec[kDepth] * weight[ly * kTile + lx];
      // Clear the weights written, so the next Gaussian's untouched pixels read zero.
      for (int ly = box.y0; ly <= box.y1; ++ly)
        std::fill(&weight[ly * kTile + box.x0], &weight[ly * kTile + box.x1] + 1, 0.0f);
    }
    tile_evaluations[t] = evaluations;
    for (int k = 0; k < kTilePixels; ++k) {
      const int x = x0 + k % kTile, y = y0 + k / kTile;
      if (x >= W || y >= H) continue;
      const size_t pixel = static_cast<size_t>(y) * W + x;
      for (int c = 0; c < C; ++c)
        output->image[static_cast<size_t>(c) * W * H + pixel] =
            acc[static_cast<size_t>(c) * kTilePixels + k] + T[k] * (options.background ? options.background[c] : 0.0f);
      output->alpha[pixel] = 1 - T[k];
      if (options.depth) output->depth[pixel] = depth_acc[k];
      final_transmittance_[pixel] = T[k];
      last_contributor_[pixel] = static_cast<uint32_t>(last[k]);
    }
  });

  stats_ = RenderStats{};
  visible_.assign(static_cast<size_t>(N), 0);
  for (int i = 0; i < N; ++i) {
    visible_[i] = counts[i + 1] > counts[i];
    stats_.visible_gaussians += visible_[i];
  }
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
  const uint32_t num_pairs = static_cast<uint32_t>(pair_gaussian_.size());

  // Per pair: gradients of the 2D mean, conic, opacity and depth from that tile's pixels. Per
  // Gaussian channel gradients go to one of two accumulators by tile colour (checkerboard), each
  // filled by its tiles in order, then added in a fixed order: results do not depend on threads.
  enum PairField { kGu, kGv, kGA, kGB, kGC, kGOpacity, kGDepth, kPairFields };
  std::vector<S> pair_grads(static_cast<size_t>(num_pairs) * kPairFields, 0.0f);
  std::array<std::vector<S>, 2> lane_values;
  for (auto& lane : lane_values) lane.assign(static_cast<size_t>(N) * C, 0.0f);
  const S* background = options_.background;

  tbb::parallel_for(0, 2, [&](int lane) {
    std::vector<S> g_pixel(static_cast<size_t>(C) * kTilePixels);  // upstream, per tile
    std::vector<S> rec_color(static_cast<size_t>(C) * kTilePixels);  // colour behind
    std::array<S, kTilePixels> T, T_final, g_alpha, g_depth, rec_depth, bg_dot, px, py;
    std::array<uint32_t, kTilePixels> last;
    std::vector<v8f> acc_values(static_cast<size_t>(C));
    for (int t = 0; t < grid.count(); ++t) {
      const int tx = t % grid.cols, ty = t / grid.cols;
      if ((tx + ty) % 2 != lane) continue;
      const uint32_t begin = tile_ranges_[t], end = tile_ranges_[t + 1];
      if (begin == end) continue;
      const int x0 = tx * kTile, y0 = ty * kTile;
      uint32_t max_last = 0;
      for (int k = 0; k < kTilePixels; ++k) {
        const int x = x0 + k % kTile, y = y0 + k / kTile;
        px[k] = x + 0.5f;
        py[k] = y + 0.5f;
        const bool inside = x < W && y < H;
        const size_t pixel = static_cast<size_t>(y) * W + x;
        last[k] = inside ? last_contributor_[pixel] : 0;
        max_last = std::max(max_last, last[k]);
        T_final[k] = T[k] = inside ? final_transmittance_[pixel] : 1.0f;
        g_alpha[k] = inside && grad_alpha ? grad_alpha[pixel] : 0.0f;
        g_depth[k] = inside && grad_depth ? grad_depth[pixel] : 0.0f;
        rec_depth[k] = 0;
        S dot = 0;
        for (int c = 0; c < C; ++c) {
          const S g = inside ? grad_image[static_cast<size_t>(c) * W * H + pixel] : 0.0f;
          g_pixel[static_cast<size_t>(c) * kTilePixels + k] = g;
          rec_color[static_cast<size_t>(c) * kTilePixels + k] = 0;
          if (background) dot += background[c] * g;
        }
        bg_dot[k] = dot;
      }
      // Back to front over the pairs that some pixel of the tile blended.
      for (uint32_t j = begin + max_last; j-- > begin;) {
        const uint32_t g = pair_gaussian_[j];
        const S* rec = &projected_[static_cast<size_t>(g) * kFields];
        const S* values = gaussians.values + static_cast<size_t>(g) * C;
        S* lane_g = &lane_values[lane][static_cast<size_t>(g) * C];
        S* pg = &pair_grads[static_cast<size_t>(j) * kPairFields];
        const uint32_t rank = j - begin + 1;
        const SubRect box = Reach(rec, x0, y0);
        if constexpr (std::is_same_v<S, float>) {
          // 8 lanes per half tile row, the same per-pixel arithmetic as the scalar loop below (which
          // the double instantiation runs); lane sums are reduced once per pair, in a fixed order.
          v8f acc_u{}, acc_v{}, acc_A{}, acc_B{}, acc_C{}, acc_o{}, acc_d{};
          std::fill(acc_values.begin(), acc_values.end(), v8f{});
          const float A = rec[kA], B = rec[kB], Cc = rec[kC], opacity = rec[kOpacity], depth = rec[kDepth];
          for (int ly = box.y0; ly <= box.y1; ++ly)
            for (int chunk = box.x0 / 8; chunk <= box.x1 / 8; ++chunk) {
              const int k0 = ly * kTile + 8 * chunk;
              const v8i col = v8i{0, 1, 2, 3, 4, 5, 6, 7} + 8 * chunk;
              v8i lastv;
              std::memcpy(&lastv, &last[k0], sizeof(lastv));
              const v8i live = (col >= box.x0) & (col <= box.x1) & (static_cast<int32_t>(rank) <= lastv);
              v8f pxv, pyv, Tv, Tf, ga, gd, bg;
              std::memcpy(&pxv, &px[k0], sizeof(pxv));
              std::memcpy(&pyv, &py[k0], sizeof(pyv));
              const v8f dx = pxv - rec[kU], dy = pyv - rec[kV];
              const v8f power = -0.5f * (A * dx * dx + Cc * dy * dy) - B * dx * dy;
              const v8f G = FastExp8(power);
              const v8f raw = opacity * G;
              const v8f alpha = raw < kMaxAlpha ? raw : v8f{} + kMaxAlpha;
              const v8i m = live & (power <= 0) & (alpha >= kMinAlpha);
              if (!(m[0] | m[1] | m[2] | m[3] | m[4] | m[5] | m[6] | m[7])) continue;
              std::memcpy(&Tv, &T[k0], sizeof(Tv));
              Tv = m ? Tv / (1 - alpha) : Tv;
              std::memcpy(&T[k0], &Tv, sizeof(Tv));
              const v8f w = alpha * Tv;
              v8f d_alpha{};
              for (int c = 0; c < C; ++c) {
                const size_t at = static_cast<size_t>(c) * kTilePixels + k0;
                v8f gp, rc;
                std::memcpy(&gp, &g_pixel[at], sizeof(gp));
                std::memcpy(&rc, &rec_color[at], sizeof(rc));
                acc_values[c] += m ? w * gp : v8f{};
                d_alpha += (values[c] - rc) * gp;
                rc = m ? alpha * values[c] + (1 - alpha) * rc : rc;
                std::memcpy(&rec_color[at], &rc, sizeof(rc));
              }
              d_alpha *= Tv;
              std::memcpy(&Tf, &T_final[k0], sizeof(Tf));
              std::memcpy(&ga, &g_alpha[k0], sizeof(ga));
              std::memcpy(&bg, &bg_dot[k0], sizeof(bg));
              d_alpha += (-bg + ga) * Tf / (1 - alpha);
              if (grad_depth) {
                v8f rd;
                std::memcpy(&gd, &g_depth[k0], sizeof(gd));
                std::memcpy(&rd, &rec_depth[k0], sizeof(rd));
                d_alpha += (depth - rd) * Tv * gd;
                rd = m ? alpha * depth + (1 - alpha) * rd : rd;
                std::memcpy(&rec_depth[k0], &rd, sizeof(rd));
                acc_d += m ? w * gd : v8f{};
              }
              const v8i mg = m & (raw <= kMaxAlpha);  // clamped alphas do not move
              const v8f d_power = G * (opacity * d_alpha);
              acc_o += mg ? G * d_alpha : v8f{};
              acc_u += mg ? d_power * (A * dx + B * dy) : v8f{};
              acc_v += mg ? d_power * (Cc * dy + B * dx) : v8f{};
              acc_A += mg ? d_power * (-0.5f * dx * dx) : v8f{};
              acc_B += mg ? d_power * (-dx * dy) : v8f{};
              acc_C += mg ? d_power * (-0.5f * dy * dy) : v8f{};
            }
          pg[kGu] += Sum8(acc_u);
          pg[kGv] += Sum8(acc_v);
          pg[kGA] += Sum8(acc_A);
          pg[kGB] += Sum8(acc_B);
          pg[kGC] += Sum8(acc_C);
          pg[kGOpacity] += Sum8(acc_o);
          pg[kGDepth] += Sum8(acc_d);
          for (int c = 0; c < C; ++c) lane_g[c] += Sum8(acc_values[c]);
          continue;
        }
        for (int ly = box.y0; ly <= box.y1; ++ly)
        for (int lx = box.x0; lx <= box.x1; ++lx) {
          const int k = ly * kTile + lx;
          if (rank > last[k]) continue;
          const S dx = px[k] - rec[kU], dy = py[k] - rec[kV];
          const S power = Power(rec[kA], rec[kB], rec[kC], dx, dy);
          if (power > 0) continue;
          const S G = BlendExp(power);
          const S raw_alpha = rec[kOpacity] * G;
          const S alpha = MinOf<S>(raw_alpha, kMaxAlpha);
          if (alpha < kMinAlpha) continue;
          T[k] /= (1 - alpha);  // transmittance in front of this Gaussian
          const S w = alpha * T[k];
          // d pixel / d alpha: own colour minus what shows through from behind, scaled by T.
          S d_alpha = 0;
          for (int c = 0; c < C; ++c) {
            const size_t at = static_cast<size_t>(c) * kTilePixels + k;
            const S gp = g_pixel[at];
            lane_g[c] += w * gp;
            d_alpha += (values[c] - rec_color[at]) * gp;
            rec_color[at] = alpha * values[c] + (1 - alpha) * rec_color[at];
          }
          d_alpha *= T[k];
          // The background and the alpha output see the final transmittance.
          d_alpha += (-bg_dot[k] + g_alpha[k]) * T_final[k] / (1 - alpha);
          if (grad_depth) {
            d_alpha += (rec[kDepth] - rec_depth[k]) * T[k] * g_depth[k];
            rec_depth[k] = alpha * rec[kDepth] + (1 - alpha) * rec_depth[k];
            pg[kGDepth] += w * g_depth[k];
          }
          if (raw_alpha > kMaxAlpha) continue;  // clamped: alpha does not move
          const S d_G = rec[kOpacity] * d_alpha;
          const S d_power = G * d_G;
          pg[kGOpacity] += G * d_alpha;
          pg[kGu] += d_power * (rec[kA] * dx + rec[kB] * dy);
          pg[kGv] += d_power * (rec[kC] * dy + rec[kB] * dx);
          pg[kGA] += d_power * (-0.5f * dx * dx);
          pg[kGB] += d_power * (-dx * dy);
          pg[kGC] += d_power * (-0.5f * dy * dy);
        }
      }
    }
  });

  // Pairs of each Gaussian in tile order, so the per-Gaussian sums have a fixed order.
  std::vector<uint32_t> offsets(static_cast<size_t>(N) + 1, 0);
  for (uint32_t j = 0; j < num_pairs; ++j) ++offsets[pair_gaussian_[j] + 1];
  std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
  std::vector<uint32_t> pairs_of(num_pairs);
  {
    std::vector<uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (uint32_t j = 0; j < num_pairs; ++j) pairs_of[fill[pair_gaussian_[j]]++] = j;
  }

  out->means.assign(static_cast<size_t>(N) * 3, 0.0f);
  out->log_scales.assign(static_cast<size_t>(N) * 3, 0.0f);
  out->rotations.assign(static_cast<size_t>(N) * 4, 0.0f);
  out->opacity_logits.assign(static_cast<size_t>(N), 0.0f);
  out->values.resize(static_cast<size_t>(N) * C);
  out->mean2d_norm.assign(static_cast<size_t>(N), 0.0f);
  tbb::parallel_for(tbb::blocked_range<int>(0, N, 256), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i < r.end(); ++i) {
      for (int c = 0; c < C; ++c) {
        const size_t at = static_cast<size_t>(i) * C + c;
        out->values[at] = lane_values[0][at] + lane_values[1][at];
      }
      if (offsets[i] == offsets[i + 1]) continue;
      ProjectionGradient<S> pg{};
      for (uint32_t k = offsets[i]; k < offsets[i + 1]; ++k) {
        const S* p = &pair_grads[static_cast<size_t>(pairs_of[k]) * kPairFields];
        pg.u += p[kGu];
        pg.v += p[kGv];
        pg.conic[0] += p[kGA];
        pg.conic[1] += p[kGB];
        pg.conic[2] += p[kGC];
        pg.opacity += p[kGOpacity];
        pg.depth += p[kGDepth];
      }
      const S gx = pg.u * S(0.5 * W), gy = pg.v * S(0.5 * H);  // d pixel / d ndc = size / 2
      out->mean2d_norm[i] = std::sqrt(gx * gx + gy * gy);
      ProjectBackward(camera, gaussians, i, pg, &out->means[3 * i], &out->log_scales[3 * i],
                      &out->rotations[4 * i], &out->opacity_logits[i]);
    }
  });
}

template class BasicRasterizer<float>;
template class BasicRasterizer<double>;

}  // namespace sg::raster
