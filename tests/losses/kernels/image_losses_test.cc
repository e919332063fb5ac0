#include "losses/kernels/image_losses.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <tuple>
#include <vector>

#include "tests/expect_error.h"

namespace sg {
namespace {

template <typename S>
struct Image {
  int channels, height, width;
  std::vector<S> values;
  Image(int c, int h, int w, S fill = 0)
      : channels(c), height(h), width(w), values(size_t(c) * h * w, fill) {}
  BasicPlanarImage<S> view() const { return {values.data(), channels, height, width}; }
};

template <typename S = double>
Image<S> RandomImage(int c, int h, int w, uint32_t seed) {
  Image<S> image(c, h, w);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (S& v : image.values) v = static_cast<S>(u(rng));
  return image;
}

// A target that differs from `x` by at least 0.05 everywhere (no L1 ties within FD steps).
template <typename S>
Image<S> FarTarget(const Image<S>& x, uint32_t seed) {
  Image<S> y = x;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.05, 0.4);
  for (S& v : y.values) v += static_cast<S>((rng() & 1) ? u(rng) : -u(rng));
  return y;
}

// A blurred-and-noised copy of x: SSIM around 0.5, as early in training.
Image<double> NoisyTarget(const Image<double>& x, uint32_t seed, double sigma) {
  Image<double> y = x;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  for (double& v : y.values) v = 0.5 * v + 0.25 + noise(rng);
  return y;
}

Image<float> ToFloat(const Image<double>& x) {
  Image<float> f(x.channels, x.height, x.width);
  std::copy(x.values.begin(), x.values.end(), f.values.begin());
  return f;
}

// Direct 2D window sums with zero padding, in double: the SSIM of 3DGS utils/loss_utils.py,
// written independently of the separable implementation.
double NaiveSsim(const Image<double>& x, const Image<double>& y, int window = 11,
                 double sigma = 1.5) {
  const int half = window / 2;
  std::vector<double> g(window);
  double total = 0.0;
  for (int k = 0; k < window; ++k)
    total += g[k] = std::exp(-(k - half) * (k - half) / (2 * sigma * sigma));
  const double c1 = 1e-4, c2 = 9e-4;
  double sum = 0.0;
  const int h = x.height, w = x.width;
  for (int c = 0; c < x.channels; ++c) {
    const double* xc = x.values.data() + size_t(c) * h * w;
    const double* yc = y.values.data() + size_t(c) * h * w;
    for (int i = 0; i < h; ++i) {
      for (int j = 0; j < w; ++j) {
        double mx = 0, my = 0, exx = 0, eyy = 0, exy = 0;
        for (int di = -half; di <= half; ++di) {
          for (int dj = -half; dj <= half; ++dj) {
            const int ii = i + di, jj = j + dj;
            if (ii < 0 || ii >= h || jj < 0 || jj >= w) continue;
            const double wt = g[di + half] * g[dj + half] / (total * total);
            const double xv = xc[ii * w + jj], yv = yc[ii * w + jj];
            mx += wt * xv;
            my += wt * yv;
            exx += wt * xv * xv;
            eyy += wt * yv * yv;
            exy += wt * xv * yv;
          }
        }
        const double sxx = exx - mx * mx, syy = eyy - my * my, sxy = exy - mx * my;
        sum += (2 * mx * my + c1) * (2 * sxy + c2) / ((mx * mx + my * my + c1) * (sxx + syy + c2));
      }
    }
  }
  return sum / (double(x.channels) * h * w);
}

// Central differences of f with respect to every value of x.
std::vector<double> FiniteDifferences(Image<double> x,
                                      const std::function<double(const Image<double>&)>& f,
                                      double step = 1e-5) {
  std::vector<double> g(x.values.size());
  for (size_t k = 0; k < x.values.size(); ++k) {
    const double v = x.values[k];
    x.values[k] = v + step;
    const double f_up = f(x);
    x.values[k] = v - step;
    const double f_down = f(x);
    x.values[k] = v;
    g[k] = (f_up - f_down) / (2 * step);
  }
  return g;
}

// Per entry |analytic - numeric| <= tolerance * max(|numeric|, 1% of the largest |numeric|).
void ExpectGradientsClose(const std::vector<double>& analytic, const std::vector<double>& numeric,
                          double tolerance) {
  ASSERT_EQ(analytic.size(), numeric.size());
  double scale = 0.0;
  for (double v : numeric) scale = std::max(scale, std::abs(v));
  ASSERT_GT(scale, 0.0);
  int bad = 0;
  for (size_t k = 0; k < numeric.size() && bad < 10; ++k) {
    const double bound = tolerance * std::max(std::abs(numeric[k]), 1e-2 * scale);
    if (std::abs(analytic[k] - numeric[k]) <= bound) continue;
    ++bad;
    ADD_FAILURE() << "entry " << k << ": analytic " << analytic[k] << " numeric " << numeric[k];
  }
}

TEST(ImageLossL1, MatchesHandValueAndSignGradient) {
  Image<float> x(1, 1, 4), y(1, 1, 4);
  x.values = {0.0f, 0.5f, 1.0f, 0.25f};
  y.values = {0.5f, 0.5f, 0.0f, 0.5f};
  std::vector<float> g;
  EXPECT_DOUBLE_EQ(L1Loss(x.view(), y.view(), &g), (0.5 + 0.0 + 1.0 + 0.25) / 4);
  EXPECT_EQ(g, (std::vector<float>{-0.25f, 0.0f, 0.25f, -0.25f}));
  EXPECT_DOUBLE_EQ(L1Loss(x.view(), y.view()), (0.5 + 0.0 + 1.0 + 0.25) / 4);
}

TEST(ImageLossL1, GradientMatchesFiniteDifferences) {
  const Image<double> x = RandomImage(3, 20, 17, 1), y = FarTarget(x, 2);
  std::vector<double> g;
  L1Loss(x.view(), y.view(), &g);
  ExpectGradientsClose(
      g, FiniteDifferences(x, [&](const Image<double>& xi) { return L1Loss(xi.view(), y.view()); }),
      1e-8);
}

TEST(Ssim, OfImageWithItselfIsOneWithZeroGradient) {
  const Image<double> x = RandomImage(3, 20, 17, 3);
  std::vector<double> g;
  EXPECT_NEAR(Ssim(x.view(), x.view(), {}, &g), 1.0, 1e-14);
  ASSERT_EQ(g.size(), x.values.size());
  for (double v : g) EXPECT_NEAR(v, 0.0, 1e-12);
  const Image<float> f = ToFloat(x);
  std::vector<float> gf;
  EXPECT_NEAR(Ssim(f.view(), f.view(), {}, &gf), 1.0, 1e-6);
  for (float v : gf) EXPECT_NEAR(v, 0.0f, 1e-6f);
}

TEST(Ssim, MatchesHandValueWithOnePixelWindow) {
  // Window 1: mu = the values, variances 0, so SSIM = (2ab + C1) / (a^2 + b^2 + C1) per pixel.
  Image<double> x(1, 2, 1), y(1, 2, 1);
  x.values = {0.5, 1.0};
  y.values = {0.25, 1.0};
  SsimOptions o;
  o.window = 1;
  const double c1 = 1e-4;
  EXPECT_NEAR(Ssim(x.view(), y.view(), o), 0.5 * ((0.25 + c1) / (0.3125 + c1) + 1.0), 1e-15);
}

TEST(Ssim, MatchesNaiveWindowSums) {
  // Images smaller than, as large as and larger than the window, and taller than a band.
  for (const auto& [c, h, w] : {std::tuple{3, 20, 17}, std::tuple{1, 7, 30}, std::tuple{2, 4, 3},
                                std::tuple{1, 11, 11}, std::tuple{1, 150, 9}}) {
    const Image<double> x = RandomImage(c, h, w, 4), y = RandomImage(c, h, w, 5);
    const Image<double> z = FarTarget(x, 6);  // correlated with x: SSIM far from 0
    for (const Image<double>* target : {&y, &z}) {
      const double naive = NaiveSsim(x, *target);
      EXPECT_NEAR(Ssim(x.view(), target->view()), naive, 1e-12) << c << "x" << h << "x" << w;
      // The float path (float window sums) on the same values.
      EXPECT_NEAR(Ssim(ToFloat(x).view(), ToFloat(*target).view()), naive, 1e-6)
          << c << "x" << h << "x" << w;
    }
  }
  SsimOptions o;
  o.window = 7;
  o.sigma = 2.5;
  const Image<double> x = RandomImage(2, 9, 12, 7), y = RandomImage(2, 9, 12, 8);
  EXPECT_NEAR(Ssim(x.view(), y.view(), o), NaiveSsim(x, y, 7, 2.5), 1e-12);
  EXPECT_NEAR(Ssim(ToFloat(x).view(), ToFloat(y).view(), o), NaiveSsim(x, y, 7, 2.5), 1e-6);
}

TEST(Ssim, GradientMatchesFiniteDifferences) {
  const Image<double> x = RandomImage(3, 20, 17, 9), y = NoisyTarget(x, 10, 0.1);
  std::vector<double> g;
  Ssim(x.view(), y.view(), {}, &g);
  ExpectGradientsClose(
      g, FiniteDifferences(x, [&](const Image<double>& xi) { return Ssim(xi.view(), y.view()); }),
      1e-6);
  // A window other than 11 goes through the general loops.
  SsimOptions o;
  o.window = 5;
  o.sigma = 0.8;
  Ssim(x.view(), y.view(), o, &g);
  ExpectGradientsClose(
      g,
      FiniteDifferences(x, [&](const Image<double>& xi) { return Ssim(xi.view(), y.view(), o); }),
      1e-6);
}

TEST(Ssim, FloatPathTracksDouble) {
  // Training runs in float (float window sums); it follows the double result on a training-like
  // pair at 3DGS's scale of values.
  const Image<double> x = RandomImage(3, 97, 131, 19), y = NoisyTarget(x, 20, 0.03);
  std::vector<double> g_double;
  std::vector<float> g_float;
  const double s_double = Ssim(x.view(), y.view(), {}, &g_double);
  const double s_float = Ssim(ToFloat(x).view(), ToFloat(y).view(), {}, &g_float);
  EXPECT_NEAR(s_float, s_double, 1e-7);
  double scale = 0.0, worst = 0.0;
  for (double v : g_double) scale = std::max(scale, std::abs(v));
  for (size_t k = 0; k < g_float.size(); ++k)
    worst = std::max(worst, std::abs(g_float[k] - g_double[k]));
  EXPECT_LT(worst, 1e-5 * scale);
}

TEST(Photometric, IsTheWeightedSumAndItsGradient) {
  const Image<double> x = RandomImage(3, 20, 17, 11), y = FarTarget(x, 12);
  const PhotometricOptions o;
  std::vector<double> g, g_l1, g_ssim;
  const double loss = PhotometricLoss(x.view(), y.view(), o, &g);
  const double l1 = L1Loss(x.view(), y.view(), &g_l1);
  const double ssim = Ssim(x.view(), y.view(), {}, &g_ssim);
  EXPECT_NEAR(loss, 0.8 * l1 + 0.2 * (1.0 - ssim), 1e-15);
  EXPECT_EQ(PhotometricLoss(x.view(), y.view(), o), loss);
  for (size_t k = 0; k < g.size(); ++k) EXPECT_NEAR(g[k], 0.8 * g_l1[k] - 0.2 * g_ssim[k], 1e-15);
  ExpectGradientsClose(
      g,
      FiniteDifferences(
          x, [&](const Image<double>& xi) { return PhotometricLoss(xi.view(), y.view(), o); }),
      1e-6);
  // And the float path.
  const Image<float> xf = ToFloat(x), yf = ToFloat(y);
  std::vector<float> gf;
  EXPECT_NEAR(PhotometricLoss(xf.view(), yf.view(), o, &gf), loss, 1e-6);
  for (size_t k = 0; k < g.size(); ++k) EXPECT_NEAR(gf[k], g[k], 1e-4 * std::abs(g_l1[0]));
}

TEST(Photometric, LambdaEndsAndPerfectFit) {
  const Image<float> x = RandomImage<float>(2, 13, 11, 13), y = FarTarget(x, 14);
  PhotometricOptions o;
  o.lambda_ssim = 0.0;
  EXPECT_EQ(PhotometricLoss(x.view(), y.view(), o), L1Loss(x.view(), y.view()));
  o.lambda_ssim = 1.0;
  EXPECT_NEAR(PhotometricLoss(x.view(), y.view(), o), 1.0 - Ssim(x.view(), y.view()), 1e-15);
  // A perfect fit is exactly 0 (never a rounding-negative value) with a zero gradient.
  std::vector<float> g;
  EXPECT_EQ(PhotometricLoss(x.view(), x.view(), {}, &g), 0.0);
  for (float v : g) EXPECT_NEAR(v, 0.0f, 1e-9f);
}

TEST(ImageLossPsnr, KnownMse) {
  Image<float> x(3, 4, 5, 0.5f), y(3, 4, 5, 0.5f);
  EXPECT_EQ(Psnr(x.view(), y.view()), std::numeric_limits<double>::infinity());
  for (size_t k = 0; k < y.values.size(); ++k) y.values[k] += (k % 2) ? 0.125f : -0.125f;
  EXPECT_NEAR(Psnr(x.view(), y.view()), 10.0 * std::log10(64.0), 1e-12);  // MSE = 1/64
  const Image<double> xd(1, 3, 3, 0.25), yd(1, 3, 3, 0.35);
  EXPECT_NEAR(Psnr(xd.view(), yd.view()), 20.0, 1e-9);  // MSE = 0.01
}

TEST(ImageLossInputs, BadInputsNameTheArgument) {
  const Image<float> x = RandomImage<float>(3, 5, 4, 15), y = RandomImage<float>(3, 5, 4, 16);
  using testing::ExpectError;
  ExpectError([&] { L1Loss<float>({nullptr, 3, 5, 4}, y.view()); }, "L1Loss rendered", "null");
  ExpectError(
      [&] {
        Ssim<float>(x.view(), {y.values.data(), 3, 0, 4});
      },
      "Ssim target", "3x0x4", "> 0");
  ExpectError(
      [&] {
        PhotometricLoss<float>(x.view(), {y.values.data(), 3, 4, 5});
      },
      "PhotometricLoss target", "3x4x5", "3x5x4");
  Image<float> bad = x;
  bad.values[2 * 20 + 1 * 4 + 3] = std::numeric_limits<float>::quiet_NaN();
  ExpectError([&] { Psnr(bad.view(), y.view()); }, "Psnr rendered", "non-finite", "channel 2",
              "row 1", "column 3");
  std::vector<float> g;
  ExpectError([&] { PhotometricLoss(bad.view(), y.view(), {}, &g); }, "PhotometricLoss rendered",
              "channel 2, row 1, column 3");
  ExpectError([&] { Ssim(y.view(), bad.view()); }, "Ssim target", "channel 2, row 1, column 3");
  bad = y;
  bad.values[7] = -std::numeric_limits<float>::infinity();
  ExpectError([&] { L1Loss(x.view(), bad.view()); }, "L1Loss target", "inf",
              "channel 0, row 1, column 3");
  Image<double> huge = RandomImage(1, 5, 4, 17);
  huge.values[6] = 1e200;  // finite, but its square overflows
  ExpectError([&] { Ssim(huge.view(), RandomImage(1, 5, 4, 18).view()); }, "Ssim", "overflowed");
  SsimOptions o;
  o.window = 10;
  ExpectError([&] { Ssim(x.view(), y.view(), o); }, "ssim.window", "odd");
  o.window = 11;
  o.sigma = 0.0;
  ExpectError([&] { Ssim(x.view(), y.view(), o); }, "ssim.sigma");
  o.sigma = 1.5;
  o.c2 = -1.0;
  ExpectError([&] { Ssim(x.view(), y.view(), o); }, "ssim.c2");
  PhotometricOptions p;
  p.lambda_ssim = 1.5;
  ExpectError([&] { PhotometricLoss(x.view(), y.view(), p); }, "lambda_ssim", "[0, 1]");
}

TEST(ImageLossThreads, ResultsAreBitIdenticalWithOneAndTwoThreads) {
  const Image<float> x = RandomImage<float>(3, 197, 131, 17), y = FarTarget(x, 18);
  struct Result {
    double photometric, ssim, l1, psnr;
    std::vector<float> grad;
  };
  const auto run = [&](int threads) {
    Result r;
    tbb::task_arena arena(threads);
    arena.execute([&] {
      r.photometric = PhotometricLoss(x.view(), y.view(), {}, &r.grad);
      r.ssim = Ssim(x.view(), y.view());
      r.l1 = L1Loss(x.view(), y.view());
      r.psnr = Psnr(x.view(), y.view());
    });
    return r;
  };
  const Result one = run(1), two = run(2);
  EXPECT_EQ(std::memcmp(&one.photometric, &two.photometric, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&one.ssim, &two.ssim, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&one.l1, &two.l1, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&one.psnr, &two.psnr, sizeof(double)), 0);
  ASSERT_EQ(one.grad.size(), two.grad.size());
  EXPECT_EQ(std::memcmp(one.grad.data(), two.grad.data(), one.grad.size() * sizeof(float)), 0);
}

}  // namespace
}  // namespace sg
