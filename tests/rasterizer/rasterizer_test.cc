// The fast rasterizer against the reference renderer: forward images within 1e-5, gradients
// (exact derivatives of the reference through dual numbers) within 1e-3 relative, on random scenes
// with Gaussians behind the camera, across tile borders, nearly degenerate, huge, off to the side
// and nearly opaque, and on a scene of over 5k Gaussians; and bit-identical with 1 and 2 threads.
#include "rasterizer/rasterizer.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <random>

#include "tests/rasterizer/dual.h"
#include "tests/rasterizer/reference_renderer.h"

namespace sg::raster {
namespace {

using testing::RefGaussian;

struct Scene {
  RasterCamera camera;
  int channels = 4;
  std::vector<float> means, log_scales, rotations, opacity_logits, values;
  int count() const { return static_cast<int>(opacity_logits.size()); }
  GaussianInputs Inputs() const {
    return {count(),           channels,         means.data(),
            log_scales.data(), rotations.data(), opacity_logits.data(),
            values.data()};
  }
  void Add(float x, float y, float z, float log_scale, float logit, std::mt19937& rng,
           float anisotropy = 0.5f) {
    std::normal_distribution<float> n(0, 1);
    std::uniform_real_distribution<float> u(0, 1);
    for (float m : {x, y, z}) means.push_back(m);
    for (int k = 0; k < 3; ++k) log_scales.push_back(log_scale + anisotropy * n(rng));
    for (int k = 0; k < 4; ++k) rotations.push_back(n(rng));
    opacity_logits.push_back(logit);
    for (int c = 0; c < channels; ++c) values.push_back(u(rng));
  }
};

RasterCamera MakeCamera(int width, int height) {
  RasterCamera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 0.5f * width / std::tan(0.5f * 0.9f);
  c.cx = 0.5f * width;
  c.cy = 0.5f * height;
  // A slightly rotated camera, so that world and camera axes differ.
  const double a = 0.2, b = -0.15;
  const double Rz[9] = {std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1};
  const double Rx[9] = {1, 0, 0, 0, std::cos(b), -std::sin(b), 0, std::sin(b), std::cos(b)};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) {
      double s = 0;
      for (int m = 0; m < 3; ++m) s += Rz[3 * r + m] * Rx[3 * m + k];
      c.R[3 * r + k] = static_cast<float>(s);
    }
  c.t[0] = 0.1f;
  c.t[1] = -0.05f;
  c.t[2] = 0.3f;
  return c;
}

// World point that lands at camera-space (x, y, z).
std::array<float, 3> WorldAt(const RasterCamera& c, float x, float y, float z) {
  const float p[3] = {x - c.t[0], y - c.t[1], z - c.t[2]};
  std::array<float, 3> w{};
  for (int k = 0; k < 3; ++k) w[k] = c.R[k] * p[0] + c.R[3 + k] * p[1] + c.R[6 + k] * p[2];
  return w;
}

Scene RandomScene(unsigned seed) {
  std::mt19937 rng(seed);
  Scene s;
  s.camera = MakeCamera(45, 37);  // 3 x 3 tiles, partial at the right and bottom
  std::uniform_real_distribution<float> u(-1, 1), depth(2, 4), logit(-1, 3);
  auto add = [&](float x, float y, float z, float ls, float lg, float aniso = 0.5f) {
    const auto w = WorldAt(s.camera, x, y, z);
    s.Add(w[0], w[1], w[2], ls, lg, rng, aniso);
  };
  for (int i = 0; i < 14; ++i)
    add(1.2f * u(rng), 1.0f * u(rng), depth(rng), std::log(0.12f), logit(rng));
  add(0.0f, 0.0f, -1.0f, std::log(0.3f), 2.0f);         // behind the camera
  add(0.1f, 0.0f, 0.1f, std::log(0.3f), 2.0f);          // in front, but before the near plane
  add(0.35f, 0.2f, 3.0f, std::log(1e-4f), 3.0f, 0.0f);  // nearly degenerate: a point
  {
    add(-0.2f, 0.3f, 3.5f, std::log(0.15f), 2.5f, 0.0f);  // a needle: two tiny axes, one long
    const int i = s.count() - 1;
    s.log_scales[3 * i] = std::log(0.6f);
    s.log_scales[3 * i + 1] = s.log_scales[3 * i + 2] = std::log(2e-4f);
  }
  add(0.0f, 0.0f, 5.0f, std::log(3.0f), -1.0f, 0.1f);  // a huge footprint over the whole image
  add(4.5f, 0.2f, 3.0f, std::log(1.2f), 1.0f, 0.1f);   // centre far to the side: clamped Jacobian
  add(0.5f, -0.3f, 2.5f, std::log(0.2f), 8.0f);        // nearly opaque: alpha clamp, early stop
  add(0.45f, -0.25f, 2.6f, std::log(0.2f), 8.0f);
  return s;
}

struct Upstream {
  std::vector<float> image, alpha, depth;
};

Upstream RandomUpstream(const Scene& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0, 1);
  const size_t pixels = static_cast<size_t>(s.camera.width) * s.camera.height;
  Upstream up;
  for (size_t k = 0; k < pixels * s.channels; ++k) up.image.push_back(n(rng));
  for (size_t k = 0; k < pixels; ++k) up.alpha.push_back(n(rng));
  for (size_t k = 0; k < pixels; ++k) up.depth.push_back(0.1f * n(rng));
  return up;
}

const float kBackground[4] = {0.2f, 0.5f, 0.9f, 0.1f};

// A background value per channel (the rasterizer reads one per channel).
std::vector<float> Background(int channels) {
  std::vector<float> bg(channels);
  for (int c = 0; c < channels; ++c) bg[c] = kBackground[c % 4];
  return bg;
}

std::vector<RefGaussian<double>> ReferenceGaussians(const Scene& s) {
  std::vector<RefGaussian<double>> ref(s.count());
  for (int i = 0; i < s.count(); ++i) {
    for (int k = 0; k < 3; ++k)
      ref[i].mean[k] = s.means[3 * i + k], ref[i].log_scale[k] = s.log_scales[3 * i + k];
    for (int k = 0; k < 4; ++k) ref[i].rotation[k] = s.rotations[4 * i + k];
    ref[i].opacity_logit = s.opacity_logits[i];
    ref[i].values.assign(s.values.begin() + i * s.channels,
                         s.values.begin() + (i + 1) * s.channels);
  }
  return ref;
}

TEST(Rasterizer, ForwardMatchesTheReference) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Scene s = RandomScene(seed);
    Rasterizer r;
    RenderOutput out;
    r.Forward(s.camera, s.Inputs(), {kBackground, true}, &out);
    std::vector<double> image, alpha, depth;
    testing::RefRender(s.camera, ReferenceGaussians(s), s.channels, kBackground, &image, &alpha,
                       &depth);
    ASSERT_EQ(out.image.size(), image.size());
    double worst = 0;
    for (size_t k = 0; k < image.size(); ++k)
      worst = std::max(worst, std::abs(out.image[k] - image[k]));
    for (size_t k = 0; k < alpha.size(); ++k)
      worst = std::max(worst, std::abs(out.alpha[k] - alpha[k]));
    double worst_depth = 0;
    for (size_t k = 0; k < depth.size(); ++k)
      worst_depth = std::max(worst_depth,
                             std::abs(out.depth[k] - depth[k]) / std::max(1.0, std::abs(depth[k])));
    EXPECT_LT(worst, 1e-5) << "seed " << seed;
    EXPECT_LT(worst_depth, 1e-5) << "seed " << seed;
    EXPECT_GT(r.stats().tile_pairs, 0);
    // The image is not trivially empty or saturated.
    double mean_alpha = 0;
    for (float a : out.alpha) mean_alpha += a;
    mean_alpha /= out.alpha.size();
    EXPECT_GT(mean_alpha, 0.2);
    EXPECT_LT(mean_alpha, 0.999);
  }
}

// The reference loss L = <up.image, image> + <up.alpha, alpha> + <up.depth, depth> in dual numbers,
// seed(index, &x) setting the derivative components of every parameter x (index: its position in
// FastRun::flat).
template <int N, typename Seed>
testing::Dual<N> ReferenceLoss(const Scene& s, const Upstream& up, Seed seed) {
  using D = testing::Dual<N>;
  std::vector<RefGaussian<D>> gs(s.count());
  int index = 0;
  auto make = [&](float value) {
    D x(value);
    seed(index++, &x);
    return x;
  };
  for (int i = 0; i < s.count(); ++i) {
    for (int k = 0; k < 3; ++k) gs[i].mean[k] = make(s.means[3 * i + k]);
    for (int k = 0; k < 3; ++k) gs[i].log_scale[k] = make(s.log_scales[3 * i + k]);
    for (int k = 0; k < 4; ++k) gs[i].rotation[k] = make(s.rotations[4 * i + k]);
    gs[i].opacity_logit = make(s.opacity_logits[i]);
    for (int c = 0; c < s.channels; ++c) gs[i].values.push_back(make(s.values[i * s.channels + c]));
  }
  std::vector<D> image, alpha, depth;
  testing::RefRender(s.camera, gs, s.channels, Background(s.channels).data(), &image, &alpha,
                     &depth);
  D loss(0);
  for (size_t k = 0; k < image.size(); ++k) loss += D(up.image[k]) * image[k];
  for (size_t k = 0; k < alpha.size(); ++k)
    loss += D(up.alpha[k]) * alpha[k] + D(up.depth[k]) * depth[k];
  return loss;
}

// Reference gradients of the loss with respect to every parameter, kChunk parameters at a time.
constexpr int kChunk = 8;
using Jet = testing::Dual<kChunk>;

std::vector<double> ReferenceGradient(const Scene& s, const Upstream& up) {
  const int total = s.count() * (11 + s.channels);
  std::vector<double> grad(total, 0.0);
  for (int start = 0; start < total; start += kChunk) {
    const Jet loss = ReferenceLoss<kChunk>(s, up, [&](int index, Jet* x) {
      if (index >= start && index < start + kChunk) x->v[index - start] = 1;
    });
    for (int k = 0; k < kChunk && start + k < total; ++k) grad[start + k] = loss.v[k];
  }
  return grad;
}

// The fast rasterizer's forward (with the background and depth) and the backward of the loss.
struct FastRun {
  RenderOutput out;
  GaussianGradients grads;
  RenderStats stats;
  std::vector<double> flat;  // the gradients in ReferenceGradient's order
};

FastRun RunFast(const Scene& s, const Upstream& up) {
  Rasterizer r;
  FastRun run;
  const std::vector<float> background = Background(s.channels);
  r.Forward(s.camera, s.Inputs(), {background.data(), true}, &run.out);
  r.Backward(up.image.data(), up.alpha.data(), up.depth.data(), &run.grads);
  run.stats = r.stats();
  const GaussianGradients& g = run.grads;
  for (int i = 0; i < s.count(); ++i) {
    for (int k = 0; k < 3; ++k) run.flat.push_back(g.means[3 * i + k]);
    for (int k = 0; k < 3; ++k) run.flat.push_back(g.log_scales[3 * i + k]);
    for (int k = 0; k < 4; ++k) run.flat.push_back(g.rotations[4 * i + k]);
    run.flat.push_back(g.opacity_logits[i]);
    for (int c = 0; c < s.channels; ++c) run.flat.push_back(g.values[i * s.channels + c]);
  }
  return run;
}

std::vector<double> FastGradient(const Scene& s, const Upstream& up) { return RunFast(s, up).flat; }

TEST(Rasterizer, BackwardMatchesTheReferenceDerivatives) {
  const char* names[] = {"mean.x", "mean.y", "mean.z", "log_scale.0", "log_scale.1",  "log_scale.2",
                         "rot.w",  "rot.x",  "rot.y",  "rot.z",       "opacity_logit"};
  for (unsigned seed : {1u, 2u, 3u}) {
    const Scene s = RandomScene(seed);
    const Upstream up = RandomUpstream(s, seed + 100);
    const std::vector<double> ref = ReferenceGradient(s, up), fast = FastGradient(s, up);
    const int per = 11 + s.channels;
    // Relative to each parameter kind's largest gradient, so that near-zero entries are judged on
    // the scale of the rest.
    for (int kind = 0; kind < per; ++kind) {
      double scale = 0;
      for (int i = 0; i < s.count(); ++i) scale = std::max(scale, std::abs(ref[i * per + kind]));
      for (int i = 0; i < s.count(); ++i) {
        const double a = fast[i * per + kind], b = ref[i * per + kind];
        EXPECT_LE(std::abs(a - b), 1e-3 * std::max(std::abs(b), 1e-2 * scale) + 1e-9)
            << "seed " << seed << " gaussian " << i << " " << (kind < 11 ? names[kind] : "value")
            << ": fast " << a << " reference " << b;
      }
    }
    // Culled Gaussians (behind the camera, before the near plane) get no gradient.
    for (int i : {14, 15})
      for (int k = 0; k < per; ++k) EXPECT_EQ(fast[i * per + k], 0.0) << i;
  }
}

// The double-precision instantiation (used by numeric gradient checks) agrees with the reference
// to rounding.
TEST(Rasterizer, DoublePrecisionMatchesTheReferenceClosely) {
  const Scene s = RandomScene(4);
  const Upstream up = RandomUpstream(s, 5);
  auto d = [](const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); };
  const std::vector<double> means = d(s.means), scales = d(s.log_scales), rots = d(s.rotations),
                            logits = d(s.opacity_logits), values = d(s.values);
  const std::vector<double> bg(kBackground, kBackground + 4);
  BasicRasterizer<double> r;
  BasicRenderOutput<double> out;
  r.Forward(s.camera,
            {s.count(), s.channels, means.data(), scales.data(), rots.data(), logits.data(),
             values.data()},
            {bg.data(), true}, &out);
  BasicGaussianGradients<double> g;
  const std::vector<double> ui = d(up.image), ua = d(up.alpha), ud = d(up.depth);
  r.Backward(ui.data(), ua.data(), ud.data(), &g);
  const std::vector<double> ref = ReferenceGradient(s, up);
  const int per = 11 + s.channels;
  double worst = 0, scale = 0;
  for (double v : ref) scale = std::max(scale, std::abs(v));
  for (int i = 0; i < s.count(); ++i) {
    std::vector<double> fast;
    for (int k = 0; k < 3; ++k) fast.push_back(g.means[3 * i + k]);
    for (int k = 0; k < 3; ++k) fast.push_back(g.log_scales[3 * i + k]);
    for (int k = 0; k < 4; ++k) fast.push_back(g.rotations[4 * i + k]);
    fast.push_back(g.opacity_logits[i]);
    for (int c = 0; c < s.channels; ++c) fast.push_back(g.values[i * s.channels + c]);
    for (int k = 0; k < per; ++k) worst = std::max(worst, std::abs(fast[k] - ref[i * per + k]));
  }
  EXPECT_LT(worst, 1e-8 * scale);
}

TEST(Rasterizer, BitIdenticalWithOneAndTwoThreads) {
  const Scene s = RandomScene(7);
  const Upstream up = RandomUpstream(s, 8);
  auto run = [&](int threads, RenderOutput* out, GaussianGradients* g) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    Rasterizer r;
    r.Forward(s.camera, s.Inputs(), {kBackground, true}, out);
    r.Backward(up.image.data(), up.alpha.data(), up.depth.data(), g);
  };
  RenderOutput o1, o2;
  GaussianGradients g1, g2;
  run(1, &o1, &g1);
  run(2, &o2, &g2);
  EXPECT_EQ(o1.image, o2.image);
  EXPECT_EQ(o1.alpha, o2.alpha);
  EXPECT_EQ(o1.depth, o2.depth);
  EXPECT_EQ(g1.means, g2.means);
  EXPECT_EQ(g1.log_scales, g2.log_scales);
  EXPECT_EQ(g1.rotations, g2.rotations);
  EXPECT_EQ(g1.opacity_logits, g2.opacity_logits);
  EXPECT_EQ(g1.values, g2.values);
}

// The replayed contributions are what the forward blended: per pixel, sum w_g value_g plus the
// final transmittance times the background is the image, and sum w_g is alpha. With 2 threads, as
// in training.
TEST(Rasterizer, ContributionsReproduceTheForward) {
  const Scene s = RandomScene(11);
  Rasterizer r;
  RenderOutput out;
  r.Forward(s.camera, s.Inputs(), {kBackground, false}, &out);
  PixelContributions pc;
  r.Contributions(&pc);
  const int W = s.camera.width, H = s.camera.height;
  ASSERT_EQ(pc.offsets.size(), static_cast<size_t>(W * H + 1));
  int64_t entries = 0;
  for (int p = 0; p < W * H; ++p) {
    double alpha = 0;
    std::vector<double> value(s.channels, 0.0);
    for (uint64_t k = pc.offsets[p]; k < pc.offsets[p + 1]; ++k, ++entries) {
      ASSERT_LT(pc.gaussian[k], static_cast<uint32_t>(s.count()));
      ASSERT_GT(pc.weight[k], 0.0f);
      alpha += pc.weight[k];
      for (int c = 0; c < s.channels; ++c)
        value[c] += pc.weight[k] * s.values[pc.gaussian[k] * s.channels + c];
    }
    ASSERT_NEAR(alpha, out.alpha[p], 1e-5) << p;
    for (int c = 0; c < s.channels; ++c)
      ASSERT_NEAR(value[c] + (1 - out.alpha[p]) * kBackground[c], out.image[c * W * H + p], 1e-5)
          << p << " " << c;
  }
  EXPECT_GT(entries, W * H);  // the scene overlaps: most pixels blend several Gaussians
}

// Pixels blend their Gaussians by depth, ties in index order (as the reference renderer does),
// among many Gaussians whose depths share some bytes (the depth sort skips those digits) and
// differ in others.
TEST(Rasterizer, BlendsByDepthWithTiesInIndexOrder) {
  std::mt19937 rng(5);
  Scene s;
  s.channels = 1;
  s.camera = MakeCamera(64, 48);
  std::fill_n(s.camera.R, 9, 0.0f);
  s.camera.R[0] = s.camera.R[4] = s.camera.R[8] = 1;  // camera z = world z, exactly
  std::fill_n(s.camera.t, 3, 0.0f);
  const float depths[] = {2.5f, 3.0f, 3.0f, 7.0f, 40.0f};  // bytes shared by all and by some
  std::uniform_real_distribution<float> u(-0.45f, 0.45f);
  std::uniform_int_distribution<int> pick(0, 4);
  for (int i = 0; i < 150000; ++i) {
    const float z = depths[pick(rng)];
    s.Add(u(rng) * z, u(rng) * z, z, std::log(0.004f * z), -4.0f, rng, 0.0f);
  }
  Rasterizer r;
  RenderOutput out;
  r.Forward(s.camera, s.Inputs(), {}, &out);
  PixelContributions pc;
  r.Contributions(&pc);
  int64_t ties = 0;
  for (size_t p = 0; p + 1 < pc.offsets.size(); ++p)
    for (uint64_t k = pc.offsets[p] + 1; k < pc.offsets[p + 1]; ++k) {
      const uint32_t a = pc.gaussian[k - 1], b = pc.gaussian[k];
      const float za = s.means[3 * a + 2], zb = s.means[3 * b + 2];
      ASSERT_TRUE(za < zb || (za == zb && a < b)) << "pixel " << p << ": " << a << " then " << b;
      ties += za == zb;
    }
  EXPECT_GT(ties, 10000);
}

TEST(Rasterizer, EmptySceneRendersTheBackground) {
  Scene s;
  s.camera = MakeCamera(20, 10);
  Rasterizer r;
  RenderOutput out;
  r.Forward(s.camera, s.Inputs(), {kBackground, false}, &out);
  for (int c = 0; c < s.channels; ++c)
    for (int k = 0; k < 200; ++k) ASSERT_EQ(out.image[c * 200 + k], kBackground[c]);
  EXPECT_TRUE(out.depth.empty());
  GaussianGradients g;
  r.Backward(out.image.data(), nullptr, nullptr, &g);
  EXPECT_TRUE(g.means.empty());
}

TEST(Rasterizer, ManyChannels) {
  std::mt19937 rng(3);
  Scene s;
  s.channels = 35;
  s.camera = MakeCamera(33, 18);
  for (int i = 0; i < 6; ++i) {
    const auto w = WorldAt(s.camera, 0.3f * i - 0.8f, 0.1f * i - 0.3f, 3.0f);
    s.Add(w[0], w[1], w[2], std::log(0.2f), 1.0f, rng);
  }
  const Upstream up = RandomUpstream(s, 4);
  const std::vector<double> ref = ReferenceGradient(s, up), fast = FastGradient(s, up);
  double scale = 0;
  for (double v : ref) scale = std::max(scale, std::abs(v));
  for (size_t k = 0; k < ref.size(); ++k)
    EXPECT_LE(std::abs(fast[k] - ref[k]), 1e-3 * std::max(std::abs(ref[k]), 1e-3 * scale)) << k;
}

// Channels from dense_channels on, blended at a sample of the pixels only: at the sample they equal
// the dense render, elsewhere they read 0, and the gradients equal the dense render's with those
// channels' upstream gradients zeroed outside the sample (what they are not read at). Through the
// scalar (double) and SIMD (float) forms, with RGB-sized and other dense parts.
template <typename S>
void ExpectSampledChannelsMatchDense(const Scene& s, int dense, unsigned seed) {
  const int C = s.channels, W = s.camera.width, H = s.camera.height;
  const size_t plane = static_cast<size_t>(W) * H;
  std::mt19937 rng(seed);
  std::bernoulli_distribution take(0.3);
  std::vector<uint8_t> sampled(plane);
  for (uint8_t& v : sampled) v = take(rng);
  const Upstream up = RandomUpstream(s, seed + 1);
  auto as = [](const std::vector<float>& v) { return std::vector<S>(v.begin(), v.end()); };
  const std::vector<S> means = as(s.means), scales = as(s.log_scales), rots = as(s.rotations),
                       logits = as(s.opacity_logits), values = as(s.values), bg = as(Background(C)),
                       grad = as(up.image), grad_alpha = as(up.alpha);
  std::vector<S> masked = grad;
  for (int c = dense; c < C; ++c)
    for (size_t p = 0; p < plane; ++p)
      if (!sampled[p]) masked[c * plane + p] = 0;
  const BasicGaussianInputs<S> in{
      s.count(), C, means.data(), scales.data(), rots.data(), logits.data(), values.data()};
  BasicRasterizer<S> full, sparse;
  BasicRenderOutput<S> full_out, sparse_out;
  BasicRenderOptions<S> options{bg.data(), false};
  full.Forward(s.camera, in, options, &full_out);
  options.sampled = sampled.data();
  options.dense_channels = dense;
  sparse.Forward(s.camera, in, options, &sparse_out);
  for (int c = 0; c < C; ++c)
    for (size_t p = 0; p < plane; ++p) {
      const S want = c < dense || sampled[p] ? full_out.image[c * plane + p] : S(0);
      ASSERT_NEAR(sparse_out.image[c * plane + p], want, 1e-6) << "channel " << c << " pixel " << p;
    }
  EXPECT_EQ(sparse_out.alpha, full_out.alpha);
  BasicGaussianGradients<S> gf, gs;
  full.Backward(masked.data(), grad_alpha.data(), nullptr, &gf);
  sparse.Backward(grad.data(), grad_alpha.data(), nullptr, &gs);
  auto expect_close = [](const auto& a, const auto& b, const char* name) {
    ASSERT_EQ(a.size(), b.size()) << name;
    double scale = 0;
    for (size_t k = 0; k < b.size(); ++k) scale = std::max(scale, std::abs(double(b[k])));
    for (size_t k = 0; k < b.size(); ++k)
      ASSERT_NEAR(a[k], b[k], 1e-5 * scale) << name << "[" << k << "]";
  };
  expect_close(gs.values, gf.values, "d values");
  expect_close(gs.means, gf.means, "d means");
  expect_close(gs.log_scales, gf.log_scales, "d log_scales");
  expect_close(gs.rotations, gf.rotations, "d rotations");
  expect_close(gs.opacity_logits, gf.opacity_logits, "d opacity_logits");
}

TEST(Rasterizer, SampledChannelsMatchTheDenseRender) {
  for (unsigned seed : {1u, 2u}) {
    Scene s = RandomScene(seed);  // 4 channels
    ExpectSampledChannelsMatchDense<float>(s, 3, seed);
    ExpectSampledChannelsMatchDense<float>(s, 1, seed);
    ExpectSampledChannelsMatchDense<double>(s, 3, seed);
    ExpectSampledChannelsMatchDense<double>(s, 0, seed);
  }
}

// More than 5k visible Gaussians over 7 x 5 tiles (partial at the right and bottom), every 100th
// large, a few culled. Binning splits the depth-sorted visible Gaussians into blocks of 1024 (seven
// here) that make their pairs in parallel, each tile's list merging the blocks in order; with 4
// channels the backward makes its pair records in two windows of tiles, so the Gaussians across
// the windows' border sum their pairs in two goes.
Scene LargeScene(unsigned seed) {
  std::mt19937 rng(seed);
  Scene s;
  s.camera = MakeCamera(100, 72);
  std::uniform_real_distribution<float> u(-1, 1), depth(1.5f, 6), logit(-2, 4);
  for (int i = 0; i < 6200; ++i) {
    const float z = depth(rng), scale = i % 100 == 0 ? 0.06f : 0.008f;
    const auto w = WorldAt(s.camera, 0.5f * z * u(rng), 0.36f * z * u(rng), z);
    s.Add(w[0], w[1], w[2], std::log(scale * z), logit(rng), rng);
  }
  for (float z : {-1.0f, -2.0f, 0.1f, 0.15f}) {  // behind the camera, before the near plane
    const auto w = WorldAt(s.camera, 0.1f * u(rng), 0.1f * u(rng), z);
    s.Add(w[0], w[1], w[2], std::log(0.2f), 2.0f, rng);
  }
  return s;
}

template <typename V>
void ExpectFinite(const char* name, const V& v, size_t size) {
  ASSERT_EQ(v.size(), size) << name;
  for (size_t k = 0; k < v.size(); ++k) ASSERT_TRUE(std::isfinite(v[k])) << name << "[" << k << "]";
}

TEST(Rasterizer, LargeSceneMatchesTheReference) {
  const Scene s = LargeScene(21);
  const Upstream up = RandomUpstream(s, 22);
  const int N = s.count(), per = 11 + s.channels, W = s.camera.width, H = s.camera.height;
  const FastRun fast = RunFast(s, up);
  ASSERT_GT(fast.stats.visible_gaussians, 5 * 1024);  // more than five binning blocks

  const size_t pixels = static_cast<size_t>(W) * H;
  ExpectFinite("image", fast.out.image, pixels * s.channels);
  ExpectFinite("alpha", fast.out.alpha, pixels);
  ExpectFinite("depth", fast.out.depth, pixels);
  const GaussianGradients& g = fast.grads;
  ExpectFinite("d means", g.means, 3 * N);
  ExpectFinite("d log_scales", g.log_scales, 3 * N);
  ExpectFinite("d rotations", g.rotations, 4 * N);
  ExpectFinite("d opacity_logits", g.opacity_logits, N);
  ExpectFinite("d values", g.values, static_cast<size_t>(N) * s.channels);
  ExpectFinite("mean2d_norm", g.mean2d_norm, N);

  std::vector<double> image, alpha, depth;
  testing::RefRender(s.camera, ReferenceGaussians(s), s.channels, Background(s.channels).data(),
                     &image, &alpha, &depth);
  double worst = 0, worst_depth = 0;
  for (size_t k = 0; k < image.size(); ++k)
    worst = std::max(worst, std::abs(fast.out.image[k] - image[k]));
  for (size_t k = 0; k < pixels; ++k) {
    worst = std::max(worst, std::abs(fast.out.alpha[k] - alpha[k]));
    worst_depth = std::max(
        worst_depth, std::abs(fast.out.depth[k] - depth[k]) / std::max(1.0, std::abs(depth[k])));
  }
  EXPECT_LT(worst, 1e-5);
  EXPECT_LT(worst_depth, 1e-5);

  // Every parameter of a few large Gaussians (multiples of 100) and small ones, kWide at a time.
  constexpr int kWide = 32;
  using Wide = testing::Dual<kWide>;
  std::vector<int> params;
  for (int i : {0, 1500, 3100, 4600, 7, 2222, 3333, 5555})
    for (int k = 0; k < per; ++k) params.push_back(i * per + k);
  std::vector<double> ref(params.size());
  for (size_t start = 0; start < params.size(); start += kWide) {
    const Wide loss = ReferenceLoss<kWide>(s, up, [&](int index, Wide* x) {
      for (size_t k = start; k < std::min(params.size(), start + kWide); ++k)
        if (params[k] == index) x->v[k - start] = 1;
    });
    for (size_t k = start; k < std::min(params.size(), start + kWide); ++k)
      ref[k] = loss.v[k - start];
  }
  for (int kind = 0; kind < per; ++kind) {
    double scale = 0;
    for (size_t k = kind; k < params.size(); k += per) scale = std::max(scale, std::abs(ref[k]));
    for (size_t k = kind; k < params.size(); k += per) {
      const double a = fast.flat[params[k]], b = ref[k];
      EXPECT_LE(std::abs(a - b), 1e-3 * std::max(std::abs(b), 1e-2 * scale) + 1e-9)
          << "gaussian " << params[k] / per << " parameter " << kind << ": fast " << a
          << " reference " << b;
    }
  }

  // The whole gradient along random directions (every parameter +-1); fast and reference agree to
  // about 5e-6 of the gradient's norm.
  std::mt19937 rng(23);
  std::vector<double> directions(fast.flat.size() * kWide);
  for (double& d : directions) d = rng() & 1 ? 1.0 : -1.0;
  const Wide loss = ReferenceLoss<kWide>(s, up, [&](int index, Wide* x) {
    for (int k = 0; k < kWide; ++k) x->v[k] = directions[static_cast<size_t>(index) * kWide + k];
  });
  double norm = 0;
  for (double v : fast.flat) norm += v * v;
  norm = std::sqrt(norm);
  for (int k = 0; k < kWide; ++k) {
    double along = 0;
    for (size_t i = 0; i < fast.flat.size(); ++i) along += directions[i * kWide + k] * fast.flat[i];
    EXPECT_LE(std::abs(along - loss.v[k]), 1e-4 * norm)
        << "direction " << k << ": fast " << along << " reference " << loss.v[k];
  }

  // Culled Gaussians get no gradient.
  for (int i = N - 4; i < N; ++i)
    for (int k = 0; k < per; ++k) EXPECT_EQ(fast.flat[i * per + k], 0.0) << i;
}

TEST(Rasterizer, SampledChannelsMatchTheDenseRenderOnALargeScene) {
  ExpectSampledChannelsMatchDense<float>(LargeScene(23), 3, 24);
}

}  // namespace
}  // namespace sg::raster
