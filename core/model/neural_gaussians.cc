#include "core/model/neural_gaussians.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace sg {
namespace {

template <typename S>
S Sigmoid(S x) {
  return S(1) / (S(1) + std::exp(-x));
}

// log(1 + e^x) without overflow.
template <typename S>
S Softplus(S x) {
  return x > S(0) ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x));
}

// The rasterizer takes opacity logits: logit(tanh(o)) = log tanh(o) - log 2 + softplus(2 o) for
// o > 0, which stays finite where tanh(o) rounds to 1; its derivative is
// (1 - tanh²(o)) / tanh(o) + 2 sigmoid(2 o).
template <typename S>
S LogitOfTanh(S o) {
  return std::log(std::tanh(o)) - S(std::log(2.0)) + Softplus(S(2) * o);
}
template <typename S>
S LogitOfTanhDerivative(S o) {
  const S t = std::tanh(o);
  return (S(1) - t * t) / t + S(2) * Sigmoid(S(2) * o);
}

// Per-anchor work, rows in parallel; every row touches only its own anchor's entries, so the
// results do not depend on the threads.
template <typename F>
void ForEachAnchorRow(int rows, F&& f) {
  tbb::parallel_for(tbb::blocked_range<int>(0, rows, 256),
                    [&](const tbb::blocked_range<int>& range) {
                      for (int r = range.begin(); r < range.end(); ++r) f(r);
                    });
}

}  // namespace

std::vector<int> FrustumCullAnchors(const raster::RasterCamera& cam, int num_anchors,
                                    const double* positions, const double* offsets,
                                    const double* scaling, int k) {
  constexpr double kMarginPixels = 2.0;
  const double fx = cam.fx, fy = cam.fy;
  const double left = cam.cx + kMarginPixels, right = cam.width - cam.cx + kMarginPixels;
  const double top = cam.cy + kMarginPixels, bottom = cam.height - cam.cy + kMarginPixels;
  const double n_left = std::hypot(fx, left), n_right = std::hypot(fx, right);
  const double n_top = std::hypot(fy, top), n_bottom = std::hypot(fy, bottom);
  std::vector<int> visible;
  for (int i = 0; i < num_anchors; ++i) {
    const double* x = positions + 3 * i;
    const double* s = scaling + 6 * i;
    double reach = 0;
    for (int j = 0; j < k; ++j) {
      double r2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double d = offsets[size_t(i) * 3 * k + 3 * j + a] * std::exp(s[a]);
        r2 += d * d;
      }
      reach = std::max(reach, std::sqrt(r2));
    }
    const double radius = reach + 4.0 * std::exp(std::max({s[3], s[4], s[5]}));
    double p[3];
    for (int r = 0; r < 3; ++r)
      p[r] = cam.R[3 * r] * x[0] + cam.R[3 * r + 1] * x[1] + cam.R[3 * r + 2] * x[2] + cam.t[r];
    // Signed distances to the four side planes through the camera centre (inside positive).
    const bool inside = p[2] + radius > cam.near_plane &&
                        (fx * p[0] + left * p[2]) / n_left > -radius &&
                        (right * p[2] - fx * p[0]) / n_right > -radius &&
                        (fy * p[1] + top * p[2]) / n_top > -radius &&
                        (bottom * p[2] - fy * p[1]) / n_bottom > -radius;
    if (inside) visible.push_back(i);
  }
  return visible;
}

template <typename S>
void NeuralGaussianDecoder<S>::Decode(const AnchorModelOptions& sizes, int num_anchors,
                                      const double* const* params,
                                      const raster::RasterCamera& camera, bool segmentation,
                                      NeuralGaussians<S>* out) {
  sizes_ = sizes;
  num_anchors_ = num_anchors;
  parameters_ = params;
  segmentation_ = segmentation;
  const int k = sizes.num_offsets, F = sizes.feature_dim, Fs = sizes.segmentation_dim;
  const int Di = sizes.instance_dim, Dh = sizes.hierarchical_dim;
  for (int a = 0; a < 3; ++a)
    centre_[a] = S(-(camera.R[a] * camera.t[0] + camera.R[3 + a] * camera.t[1] +
                     camera.R[6 + a] * camera.t[2]));
  visible_ = FrustumCullAnchors(camera, num_anchors, params[kPositionBlock], params[kOffsetsBlock],
                                params[kScalingBlock], k);
  const int n = static_cast<int>(visible_.size());

  const std::vector<MlpShape> shapes = AnchorModel::DecoderShapes(sizes);
  const int decoders = segmentation ? kNumDecoders : kInstanceDecoder;
  for (int d = 0; d < decoders; ++d)
    decoders_[d] = MlpWeights<S>(shapes[d], params + kFirstDecoderBlock + 4 * d);

  geometry_input_.resize(n, F + 4);
  if (segmentation) segmentation_input_.resize(n, Fs + 3);
  ForEachAnchorRow(n, [&](int r) {
    const int i = visible_[r];
    const double* x = params[kPositionBlock] + 3 * i;
    S u[3];
    for (int a = 0; a < 3; ++a) u[a] = S(x[a]) - centre_[a];
    const S dist = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (int c = 0; c < F; ++c) geometry_input_(r, c) = S(params[kFeatureBlock][size_t(i) * F + c]);
    for (int a = 0; a < 3; ++a) geometry_input_(r, F + a) = u[a] / dist;
    geometry_input_(r, F + 3) = dist;
    if (segmentation) {
      for (int c = 0; c < Fs; ++c)
        segmentation_input_(r, c) = S(params[kSegmentationBlock][size_t(i) * Fs + c]);
      for (int a = 0; a < 3; ++a) segmentation_input_(r, Fs + a) = S(x[a]);
    }
  });
  for (int d = 0; d < decoders; ++d)
    decoders_[d].Forward(d < kInstanceDecoder ? geometry_input_ : segmentation_input_, &output_[d],
                         &hidden_[d]);

  // Gather the Gaussians with positive opacity: their indices first (in anchor order, so the
  // layout does not depend on the threads), then their attributes, anchor rows in parallel.
  const int C = 3 + (segmentation ? Di + Dh : 0);
  *out = NeuralGaussians<S>();
  out->channels = C;
  gaussian_of_.assign(size_t(n) * k, -1);
  for (int r = 0; r < n; ++r)
    for (int j = 0; j < k; ++j)
      if (output_[kOpacityDecoder](r, j) > S(0)) gaussian_of_[size_t(r) * k + j] = out->count++;
  const size_t count = size_t(out->count);
  out->anchor.resize(count);
  out->slot.resize(count);
  out->opacity.resize(count);
  out->opacity_logits.resize(count);
  out->means.resize(3 * count);
  out->log_scales.resize(3 * count);
  out->rotations.resize(4 * count);
  out->values.resize(C * count);
  ForEachAnchorRow(n, [&](int r) {
    const int i = visible_[r];
    const double* x = params[kPositionBlock] + 3 * i;
    const double* s = params[kScalingBlock] + 6 * i;
    const double* offsets = params[kOffsetsBlock] + size_t(i) * 3 * k;
    for (int j = 0; j < k; ++j) {
      const int q = gaussian_of_[size_t(r) * k + j];
      if (q < 0) continue;
      const S o = output_[kOpacityDecoder](r, j);
      out->anchor[q] = i;
      out->slot[q] = j;
      out->opacity[q] = std::tanh(o);
      out->opacity_logits[q] = LogitOfTanh(o);
      for (int a = 0; a < 3; ++a)
        out->means[3 * size_t(q) + a] = S(x[a]) + S(offsets[3 * j + a]) * S(std::exp(s[a]));
      const S* cov = &output_[kCovDecoder](r, 7 * j);
      // log(exp(s) sigmoid(v)) = s + log sigmoid(v) = s - softplus(-v).
      for (int a = 0; a < 3; ++a)
        out->log_scales[3 * size_t(q) + a] = S(s[3 + a]) - Softplus(-cov[a]);
      for (int a = 0; a < 4; ++a) out->rotations[4 * size_t(q) + a] = cov[3 + a];
      S* value = &out->values[size_t(q) * C];
      for (int c = 0; c < 3; ++c) value[c] = Sigmoid(output_[kColorDecoder](r, 3 * j + c));
      if (segmentation) {
        for (int c = 0; c < Di; ++c) value[3 + c] = output_[kInstanceDecoder](r, j * Di + c);
        for (int c = 0; c < Dh; ++c)
          value[3 + Di + c] = output_[kHierarchicalDecoder](r, j * Dh + c);
      }
    }
  });
}

template <typename S>
void NeuralGaussianDecoder<S>::Backward(const NeuralGaussianGradients<S>& g, double** grads) const {
  const AnchorModelOptions& z = sizes_;
  const int k = z.num_offsets, F = z.feature_dim, Fs = z.segmentation_dim, Di = z.instance_dim,
            Dh = z.hierarchical_dim;
  const int n = static_cast<int>(visible_.size());
  const int C = 3 + (segmentation_ ? Di + Dh : 0);
  const double* const* params = parameters_;
  const int per_anchor_cols[kFirstDecoderBlock] = {3, 3 * k, F, 6, Fs};
  for (int b = 0; b < kFirstDecoderBlock; ++b)
    if (grads[b]) std::fill_n(grads[b], size_t(num_anchors_) * per_anchor_cols[b], 0.0);

  // dL/d(decoder outputs), row per visible anchor.
  RowMatrix<S> d_out[kNumDecoders];
  const int decoders = segmentation_ ? kNumDecoders : kInstanceDecoder;
  for (int d = 0; d < decoders; ++d) d_out[d] = RowMatrix<S>::Zero(n, output_[d].cols());
  auto at = [](const S* p, size_t i) { return p ? p[i] : S(0); };
  ForEachAnchorRow(n, [&](int r) {  // each row writes only its own anchor's entries
    const int i = visible_[r];
    const double* s = params[kScalingBlock] + 6 * i;
    const double* offsets = params[kOffsetsBlock] + size_t(i) * 3 * k;
    for (int j = 0; j < k; ++j) {
      const int q = gaussian_of_[size_t(r) * k + j];
      if (q < 0) continue;  // dropped: no gradient, as Scaffold-GS's mask
      d_out[kOpacityDecoder](r, j) =
          at(g.opacity_logits, q) * LogitOfTanhDerivative(output_[kOpacityDecoder](r, j));
      for (int a = 0; a < 3; ++a) {
        const S dm = at(g.means, 3 * size_t(q) + a), e = S(std::exp(s[a]));
        if (grads[kOffsetsBlock])
          grads[kOffsetsBlock][size_t(i) * 3 * k + 3 * j + a] += double(dm * e);
        if (grads[kScalingBlock])
          grads[kScalingBlock][6 * i + a] += double(dm * S(offsets[3 * j + a]) * e);
        if (grads[kPositionBlock]) grads[kPositionBlock][3 * i + a] += double(dm);
        const S dls = at(g.log_scales, 3 * size_t(q) + a);
        if (grads[kScalingBlock]) grads[kScalingBlock][6 * i + 3 + a] += double(dls);
        d_out[kCovDecoder](r, 7 * j + a) = dls * Sigmoid(-output_[kCovDecoder](r, 7 * j + a));
      }
      for (int a = 0; a < 4; ++a)
        d_out[kCovDecoder](r, 7 * j + 3 + a) = at(g.rotations, 4 * size_t(q) + a);
      const S* dv = g.values ? g.values + size_t(q) * C : nullptr;
      for (int c = 0; c < 3; ++c) {
        const S y = Sigmoid(output_[kColorDecoder](r, 3 * j + c));
        d_out[kColorDecoder](r, 3 * j + c) = at(dv, c) * y * (S(1) - y);
      }
      if (segmentation_) {
        for (int c = 0; c < Di; ++c) d_out[kInstanceDecoder](r, j * Di + c) = at(dv, 3 + c);
        for (int c = 0; c < Dh; ++c)
          d_out[kHierarchicalDecoder](r, j * Dh + c) = at(dv, 3 + Di + c);
      }
    }
  });

  RowMatrix<S> d_geometry = RowMatrix<S>::Zero(n, F + 4),
               d_segmentation = RowMatrix<S>::Zero(n, Fs + 3);
  for (int d = 0; d < kNumDecoders; ++d) {
    double* const* block = grads + kFirstDecoderBlock + 4 * d;
    if (d >= decoders) {  // not decoded for this view: no influence
      const MlpShape s = AnchorModel::DecoderShapes(z)[d];
      const int sizes[4] = {s.in * s.hidden, s.hidden, s.hidden * s.out, s.out};
      for (int t = 0; t < 4; ++t)
        if (block[t]) std::fill_n(block[t], sizes[t], 0.0);
      continue;
    }
    const bool geometric = d < kInstanceDecoder;
    MlpGradients<S> mg;
    RowMatrix<S> dx;
    MlpBackward(decoders_[d], geometric ? geometry_input_ : segmentation_input_, hidden_[d],
                d_out[d], &mg, &dx);
    (geometric ? d_geometry : d_segmentation) += dx;
    const S* sources[4] = {mg.w1.data(), mg.b1.data(), mg.w2.data(), mg.b2.data()};
    const Eigen::Index counts[4] = {mg.w1.size(), mg.b1.size(), mg.w2.size(), mg.b2.size()};
    for (int t = 0; t < 4; ++t)
      if (block[t])
        for (Eigen::Index e = 0; e < counts[t]; ++e) block[t][e] = double(sources[t][e]);
  }

  ForEachAnchorRow(n, [&](int r) {
    const int i = visible_[r];
    if (grads[kFeatureBlock])
      for (int c = 0; c < F; ++c)
        grads[kFeatureBlock][size_t(i) * F + c] += double(d_geometry(r, c));
    if (segmentation_ && grads[kSegmentationBlock])
      for (int c = 0; c < Fs; ++c)
        grads[kSegmentationBlock][size_t(i) * Fs + c] += double(d_segmentation(r, c));
    if (!grads[kPositionBlock]) return;
    // dir = u / |u|, dist = |u| with u = x - centre: d dir = (I - dir dirᵀ) du / |u|, d dist = dirᵀ
    // du.
    const S dist = geometry_input_(r, F + 3);
    S dir[3], d_dir[3], dot = 0;
    for (int a = 0; a < 3; ++a) {
      dir[a] = geometry_input_(r, F + a);
      d_dir[a] = d_geometry(r, F + a);
      dot += dir[a] * d_dir[a];
    }
    for (int a = 0; a < 3; ++a) {
      S dx = (d_dir[a] - dir[a] * dot) / dist + d_geometry(r, F + 3) * dir[a];
      if (segmentation_) dx += d_segmentation(r, Fs + a);
      grads[kPositionBlock][3 * i + a] += double(dx);
    }
  });
}

template class NeuralGaussianDecoder<float>;
template class NeuralGaussianDecoder<double>;

}  // namespace sg
