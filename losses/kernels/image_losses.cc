#include "losses/kernels/image_losses.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/phase_profile.h"

namespace sg {
namespace {

template <typename S>
std::string ShapeString(const BasicPlanarImage<S>& image) {
  return std::to_string(image.channels) + "x" + std::to_string(image.height) + "x" +
         std::to_string(image.width);
}

template <typename S>
void CheckShape(const BasicPlanarImage<S>& image, const std::string& where) {
  if (image.data == nullptr) throw Error(where, "image data is null");
  if (image.channels <= 0 || image.height <= 0 || image.width <= 0)
    throw Error(where, "image shape " + ShapeString(image) + " must have sizes > 0");
}

template <typename S>
void CheckShapes(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target,
                 const char* function) {
  CheckShape(rendered, std::string(function) + " rendered");
  CheckShape(target, std::string(function) + " target");
  if (rendered.channels != target.channels || rendered.height != target.height ||
      rendered.width != target.width)
    throw Error(std::string(function) + " target", "shape " + ShapeString(target) +
                                                       " differs from the rendered image's " +
                                                       ShapeString(rendered));
}

template <typename S>
void ThrowFirstNonFinite(const BasicPlanarImage<S>& image, const std::string& where) {
  const int64_t plane = int64_t{image.height} * image.width;
  for (int64_t k = 0; k < image.size(); ++k) {
    if (std::isfinite(image.data[k])) continue;
    throw Error(where, "non-finite value " + std::to_string(image.data[k]) + " at channel " +
                           std::to_string(k / plane) + ", row " +
                           std::to_string(k % plane / image.width) + ", column " +
                           std::to_string(k % image.width));
  }
}

// Every sum below is NaN or infinite as soon as one input value is (NaN propagates through + * /,
// and each value enters its own pixel's terms with a positive weight), so the inputs are scanned
// only when a result is not finite, to name the value; the common case costs no extra pass.
template <typename S>
void CheckFiniteResult(double result, const BasicPlanarImage<S>& rendered,
                       const BasicPlanarImage<S>& target, const char* function) {
  if (std::isfinite(result)) return;
  ThrowFirstNonFinite(rendered, std::string(function) + " rendered");
  ThrowFirstNonFinite(target, std::string(function) + " target");
  throw Error(function, "the result overflowed (values far outside [0, 1]?)");
}

void CheckSsimOptions(const SsimOptions& o, const std::string& prefix) {
  if (o.window < 1 || o.window % 2 == 0)
    throw Error(prefix + "window", std::to_string(o.window) + " must be odd and >= 1");
  if (!(o.sigma > 0) || !std::isfinite(o.sigma))
    throw Error(prefix + "sigma", std::to_string(o.sigma) + " must be > 0");
  if (!(o.c1 > 0) || !std::isfinite(o.c1))
    throw Error(prefix + "c1", std::to_string(o.c1) + " must be > 0");
  if (!(o.c2 > 0) || !std::isfinite(o.c2))
    throw Error(prefix + "c2", std::to_string(o.c2) + " must be > 0");
}

template <typename S>
S* PrepareGradient(std::vector<S>* gradient, int64_t size) {
  if (gradient == nullptr) return nullptr;
  gradient->resize(size);
  return gradient->data();
}

// An array aligned to 64 bytes, so that vectorised loops split every task's buffers the same
// way; zero-initialised unless `zeroed` is false.
template <typename T>
class AlignedArray {
 public:
  explicit AlignedArray(size_t n, bool zeroed = true)
      : raw_(zeroed ? new T[n + kSlack]() : new T[n + kSlack]) {
    void* p = raw_.get();
    size_t space = (n + kSlack) * sizeof(T);
    data_ = static_cast<T*>(std::align(64, n * sizeof(T), p, space));
  }
  T* get() const { return data_; }

 private:
  static constexpr size_t kSlack = 64 / sizeof(T);
  std::unique_ptr<T[]> raw_;
  T* data_;
};

// Sum over j in [0, n) of f(j) in double, in eight interleaved partial sums: a fixed order (the
// same for every call) that still vectorises, unlike one running sum.
template <typename F>
double SumInLanes(int n, const F& f) {
  double lane[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int j = 0;
  for (; j + 8 <= n; j += 8)
    for (int l = 0; l < 8; ++l) lane[l] += f(j + l);
  double tail = 0.0;
  for (; j < n; ++j) tail += f(j);
  return ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7])) +
         tail;
}

// Per-row partial sums added in row order.
double SumInOrder(const std::vector<double>& row_sums) {
  double total = 0.0;
  for (double s : row_sums) total += s;
  return total;
}

template <typename S>
double AbsDiffRowSum(const S* x, const S* y, int width) {
  return SumInLanes(width, [&](int j) {
    return std::abs(static_cast<double>(x[j]) - static_cast<double>(y[j]));
  });
}

// sign(x - y), 0 at ties.
template <typename S>
S SignOfDifference(S x, S y) {
  return static_cast<S>((x > y) - (x < y));
}

// Sum of |x - y|; when `gradient` is non-null, writes scale * sign(x - y) over it.
template <typename S>
double L1Sum(const BasicPlanarImage<S>& x, const BasicPlanarImage<S>& y, double scale,
             S* gradient) {
  const int64_t rows = int64_t{x.channels} * x.height;
  const int w = x.width;
  const S g = static_cast<S>(scale);
  std::vector<double> row_sums(rows);
  tbb::parallel_for(tbb::blocked_range<int64_t>(0, rows, 16), [&](const auto& range) {
    for (int64_t r = range.begin(); r < range.end(); ++r) {
      const S* xr = x.data + r * w;
      const S* yr = y.data + r * w;
      row_sums[r] = AbsDiffRowSum(xr, yr, w);
      if (gradient == nullptr) continue;
      S* __restrict gr = gradient + r * w;
      for (int j = 0; j < w; ++j) gr[j] = g * SignOfDifference(xr[j], yr[j]);
    }
  });
  return SumInOrder(row_sums);
}

// 3DGS gaussian(window_size, sigma), normalised to sum 1.
std::vector<double> GaussianWindow(int window, double sigma) {
  std::vector<double> w(window);
  const int half = window / 2;
  double sum = 0.0;
  for (int k = 0; k < window; ++k) {
    const double d = k - half;
    w[k] = std::exp(-d * d / (2.0 * sigma * sigma));
    sum += w[k];
  }
  for (double& v : w) v /= sum;
  return w;
}

// The separable window as kTaps (or, for kTaps = 0, `taps`) weights. With the size known at
// compile time the tap loops unroll and the column loops vectorise with register accumulators.
template <typename S, int kTaps>
struct Taps {
  const S* w;
  int taps;
  int size() const { return kTaps > 0 ? kTaps : taps; }
};

// Vertical window sums of x, y, x², y² and xy for one output row; xrows[k] and yrows[k] are the
// input rows of tap k, or a zero row outside the image (zero padding).
template <typename S, int kTaps>
void VerticalMoments(Taps<S, kTaps> t, const S* const* xrows, const S* const* yrows, int width,
                     S* __restrict mx, S* __restrict my, S* __restrict exx, S* __restrict eyy,
                     S* __restrict exy) {
  const int n = t.size();
  for (int j = 0; j < width; ++j) {
    S a = 0, b = 0, c = 0, d = 0, e = 0;
    for (int k = 0; k < n; ++k) {
      const S xv = xrows[k][j], yv = yrows[k][j];
      const S wx = t.w[k] * xv, wy = t.w[k] * yv;
      a += wx;
      b += wy;
      c += wx * xv;
      d += wy * yv;
      e += wx * yv;
    }
    mx[j] = a;
    my[j] = b;
    exx[j] = c;
    eyy[j] = d;
    exy[j] = e;
  }
}

// Vertical window sum of one map for one output row (rows as in VerticalMoments).
template <typename S, int kTaps>
void VerticalSum(Taps<S, kTaps> t, const S* const* rows, int width, S* __restrict out) {
  const int n = t.size();
  for (int j = 0; j < width; ++j) {
    S s = 0;
    for (int k = 0; k < n; ++k) s += t.w[k] * rows[k][j];
    out[j] = s;
  }
}

// out[j] = sum_k w[k] padded[j + k]: the horizontal window over a row with size / 2 zeros on
// each side.
template <typename S, int kTaps>
void HorizontalSum(Taps<S, kTaps> t, const S* __restrict padded, int width, S* __restrict out) {
  const int n = t.size();
  for (int j = 0; j < width; ++j) {
    S s = 0;
    for (int k = 0; k < n; ++k) s += t.w[k] * padded[j + k];
    out[j] = s;
  }
}

// SSIM per pixel of one row from its window sums h[0..4] (mu_x, mu_y, E[x²], E[y²], E[xy]), and
// (kGradient) dS/dmu_x, dS/dE[x²], dS/dE[xy] with the window sums as the variables:
// S = A B / (C D), A = 2 mu_x mu_y + C1, B = 2 sigma_xy + C2, C = mu_x² + mu_y² + C1,
// D = sigma_x² + sigma_y² + C2, sigma_x² = E[x²] - mu_x², sigma_xy = E[xy] - mu_x mu_y.
template <typename S, bool kGradient>
void SsimRow(const S* const* h, int width, double c1, double c2, double* __restrict s_out,
             S* __restrict d_mu, S* __restrict d_xx, S* __restrict d_xy) {
  for (int j = 0; j < width; ++j) {
    const double mx = h[0][j], my = h[1][j];
    const double sxx = h[2][j] - mx * mx, syy = h[3][j] - my * my, sxy = h[4][j] - mx * my;
    const double a = 2.0 * mx * my + c1, b = 2.0 * sxy + c2;
    const double c = mx * mx + my * my + c1, d = sxx + syy + c2;
    const double inv_cd = 1.0 / (c * d);
    const double s = a * b * inv_cd;
    s_out[j] = s;
    if (kGradient) {
      const double inv_c = d * inv_cd, inv_d = c * inv_cd;
      d_mu[j] = static_cast<S>(2.0 * my * (b - a) * inv_cd + 2.0 * mx * s * (inv_d - inv_c));
      d_xx[j] = static_cast<S>(-s * inv_d);
      d_xy[j] = static_cast<S>(2.0 * a * inv_cd);
    }
  }
}

// Rows per band of the SSIM pass: a task runs the forward over its band plus window / 2 rows on
// each side, so that the derivative maps of those rows are still in cache for the backward over
// the band (instead of whole-image maps that stream through memory).
constexpr int kBandRows = 64;

struct SsimSums {
  double ssim = 0.0;  // sum of the SSIM map
  double l1 = 0.0;    // sum of |x - y|
};

// Sums of the SSIM map and of |x - y| over all pixels and channels. When `gradient` is non-null,
// writes ssim_scale * dSSIMsum/dx + l1_scale * sign(x - y) over it. The window sums run
// vertically, then horizontally, one output row at a time. The backward applies the same window
// to the three per-pixel derivative maps (the adjoint of a zero-padded "same" correlation with a
// symmetric kernel is that correlation):
//   dSum/dx_q = (W*d_mu)_q + 2 x_q (W*d_xx)_q + y_q (W*d_xy)_q.
template <typename S, int kTaps>
SsimSums SsimAndL1Sums(const BasicPlanarImage<S>& x, const BasicPlanarImage<S>& y,
                       const SsimOptions& options, double ssim_scale, double l1_scale,
                       S* gradient) {
  const int height = x.height, width = x.width;
  const int window = options.window, half = window / 2;
  const std::vector<double> weights = GaussianWindow(window, options.sigma);
  const std::vector<S> s_weights(weights.begin(), weights.end());
  const Taps<S, kTaps> taps{s_weights.data(), window};
  const int64_t rows = int64_t{x.channels} * height;
  const int64_t plane = int64_t{height} * width;
  const size_t padded = size_t(width) + 2 * half;
  const size_t band_span = kBandRows + 2 * half;
  const int bands = (height + kBandRows - 1) / kBandRows;
  const bool backward = gradient != nullptr;
  const S l1_g = static_cast<S>(l1_scale);

  std::vector<double> ssim_rows(rows), l1_rows(rows);
  tbb::parallel_for(tbb::blocked_range<int>(0, x.channels * bands, 1), [&](const auto& range) {
    // Forward: five padded vertical sums, five horizontal sums, the SSIM row, a zero input row.
    AlignedArray<S> fwd(5 * padded + 6 * size_t(width));
    AlignedArray<double> s_row(width, /*zeroed=*/false);
    // Backward: the band's derivative maps, three padded vertical and three horizontal sums, and
    // a zero map row.
    AlignedArray<S> maps(backward ? 3 * band_span * width : 0, /*zeroed=*/false);
    AlignedArray<S> bwd(backward ? 3 * padded + 4 * size_t(width) : 0);
    std::vector<const S*> xrows(window), yrows(window), grows(window);
    S* v[5];
    S* h[5];
    for (int m = 0; m < 5; ++m) {
      v[m] = fwd.get() + m * padded;
      h[m] = fwd.get() + 5 * padded + m * size_t(width);
    }
    const S* zero_input = fwd.get() + 5 * padded + 5 * size_t(width);
    S* bv[3];
    S* bh[3];
    for (int m = 0; m < 3; ++m) {
      bv[m] = bwd.get() + m * padded;
      bh[m] = bwd.get() + 3 * padded + m * size_t(width);
    }
    const S* zero_map = bwd.get() + 3 * padded + 3 * size_t(width);

    for (int task = range.begin(); task < range.end(); ++task) {
      const int c = task / bands;
      const int i0 = (task % bands) * kBandRows, i1 = std::min(height, i0 + kBandRows);
      const int lo = backward ? std::max(0, i0 - half) : i0;
      const int hi = backward ? std::min(height, i1 + half) : i1;
      const S* xc = x.data + c * plane;
      const S* yc = y.data + c * plane;
      S* const map[3] = {maps.get(), maps.get() + band_span * width,
                         maps.get() + 2 * band_span * width};

      for (int i = lo; i < hi; ++i) {
        for (int k = 0; k < window; ++k) {
          const int src = i + k - half;
          const bool inside = src >= 0 && src < height;
          xrows[k] = inside ? xc + int64_t{src} * width : zero_input;
          yrows[k] = inside ? yc + int64_t{src} * width : zero_input;
        }
        VerticalMoments(taps, xrows.data(), yrows.data(), width, v[0] + half, v[1] + half,
                        v[2] + half, v[3] + half, v[4] + half);
        for (int m = 0; m < 5; ++m) HorizontalSum(taps, v[m], width, h[m]);
        if (backward) {
          const size_t at = size_t(i - lo) * width;
          SsimRow<S, true>(h, width, options.c1, options.c2, s_row.get(), map[0] + at, map[1] + at,
                           map[2] + at);
        } else {
          SsimRow<S, false>(h, width, options.c1, options.c2, s_row.get(), nullptr, nullptr,
                            nullptr);
        }
        if (i < i0 || i >= i1) continue;  // a halo row, computed for the backward only
        const double* s = s_row.get();
        ssim_rows[c * int64_t{height} + i] = SumInLanes(width, [s](int j) { return s[j]; });
        l1_rows[c * int64_t{height} + i] =
            AbsDiffRowSum(xc + int64_t{i} * width, yc + int64_t{i} * width, width);
      }
      if (!backward) continue;

      for (int q = i0; q < i1; ++q) {
        for (int m = 0; m < 3; ++m) {
          for (int k = 0; k < window; ++k) {
            const int src = q + k - half;
            grows[k] = src >= 0 && src < height ? map[m] + size_t(src - lo) * width : zero_map;
          }
          VerticalSum(taps, grows.data(), width, bv[m] + half);
          HorizontalSum(taps, bv[m], width, bh[m]);
        }
        const S* xr = xc + int64_t{q} * width;
        const S* yr = yc + int64_t{q} * width;
        S* __restrict gr = gradient + c * plane + int64_t{q} * width;
        const S* h0 = bh[0];
        const S* h1 = bh[1];
        const S* h2 = bh[2];
        for (int j = 0; j < width; ++j) {
          const double d = double{h0[j]} + 2.0 * xr[j] * h1[j] + double{yr[j]} * h2[j];
          gr[j] = static_cast<S>(ssim_scale * d) + l1_g * SignOfDifference(xr[j], yr[j]);
        }
      }
    }
  });
  return {SumInOrder(ssim_rows), SumInOrder(l1_rows)};
}

template <typename S>
SsimSums SsimAndL1SumsAnyWindow(const BasicPlanarImage<S>& x, const BasicPlanarImage<S>& y,
                                const SsimOptions& options, double ssim_scale, double l1_scale,
                                S* gradient) {
  // 3DGS's window of 11 runs unrolled; other sizes through the general loops.
  if (options.window == 11)
    return SsimAndL1Sums<S, 11>(x, y, options, ssim_scale, l1_scale, gradient);
  return SsimAndL1Sums<S, 0>(x, y, options, ssim_scale, l1_scale, gradient);
}

}  // namespace

template <typename S>
double L1Loss(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target,
              std::vector<S>* gradient) {
  CheckShapes(rendered, target, "L1Loss");
  const double n = static_cast<double>(rendered.size());
  const double l1 =
      L1Sum(rendered, target, 1.0 / n, PrepareGradient(gradient, rendered.size())) / n;
  CheckFiniteResult(l1, rendered, target, "L1Loss");
  return l1;
}

template <typename S>
double Ssim(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target,
            const SsimOptions& options, std::vector<S>* gradient) {
  CheckShapes(rendered, target, "Ssim");
  CheckSsimOptions(options, "ssim.");
  const double n = static_cast<double>(rendered.size());
  const SsimSums sums = SsimAndL1SumsAnyWindow(rendered, target, options, 1.0 / n, 0.0,
                                               PrepareGradient(gradient, rendered.size()));
  CheckFiniteResult(sums.ssim + sums.l1, rendered, target, "Ssim");
  return sums.ssim / n;
}

template <typename S>
double PhotometricLoss(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target,
                       const PhotometricOptions& options, std::vector<S>* gradient) {
  CheckShapes(rendered, target, "PhotometricLoss");
  CheckSsimOptions(options.ssim, "ssim.");
  const double lambda = options.lambda_ssim;
  if (!(lambda >= 0.0 && lambda <= 1.0))
    throw Error("lambda_ssim", std::to_string(lambda) + " must be in [0, 1]");
  const double n = static_cast<double>(rendered.size());
  S* g = PrepareGradient(gradient, rendered.size());
  double l1 = 0.0, ssim = 1.0;
  if (lambda == 0.0) {
    l1 = L1Sum(rendered, target, 1.0 / n, g) / n;
  } else {
    ScopedPhase phase("D-SSIM and L1");
    const SsimSums sums =
        SsimAndL1SumsAnyWindow(rendered, target, options.ssim, -lambda / n, (1.0 - lambda) / n, g);
    l1 = sums.l1 / n;
    ssim = sums.ssim / n;
  }
  CheckFiniteResult(l1 + ssim, rendered, target, "PhotometricLoss");
  return std::max(0.0, (1.0 - lambda) * l1 + lambda * (1.0 - ssim));
}

template <typename S>
double Psnr(const BasicPlanarImage<S>& rendered, const BasicPlanarImage<S>& target) {
  CheckShapes(rendered, target, "Psnr");
  const int64_t rows = int64_t{rendered.channels} * rendered.height;
  const int w = rendered.width;
  std::vector<double> row_sums(rows);
  tbb::parallel_for(tbb::blocked_range<int64_t>(0, rows, 16), [&](const auto& range) {
    for (int64_t r = range.begin(); r < range.end(); ++r) {
      const S* xr = rendered.data + r * w;
      const S* yr = target.data + r * w;
      row_sums[r] = SumInLanes(w, [&](int j) {
        const double d = static_cast<double>(xr[j]) - static_cast<double>(yr[j]);
        return d * d;
      });
    }
  });
  const double mse = SumInOrder(row_sums) / static_cast<double>(rendered.size());
  CheckFiniteResult(mse, rendered, target, "Psnr");
  if (mse == 0.0) return std::numeric_limits<double>::infinity();
  return -10.0 * std::log10(mse);
}

#define SG_INSTANTIATE_IMAGE_LOSSES(S)                                                       \
  template double L1Loss<S>(const BasicPlanarImage<S>&, const BasicPlanarImage<S>&,          \
                            std::vector<S>*);                                                \
  template double Ssim<S>(const BasicPlanarImage<S>&, const BasicPlanarImage<S>&,            \
                          const SsimOptions&, std::vector<S>*);                              \
  template double PhotometricLoss<S>(const BasicPlanarImage<S>&, const BasicPlanarImage<S>&, \
                                     const PhotometricOptions&, std::vector<S>*);            \
  template double Psnr<S>(const BasicPlanarImage<S>&, const BasicPlanarImage<S>&);
SG_INSTANTIATE_IMAGE_LOSSES(float)
SG_INSTANTIATE_IMAGE_LOSSES(double)
#undef SG_INSTANTIATE_IMAGE_LOSSES

}  // namespace sg
