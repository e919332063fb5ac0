#include "core/model/neural_gaussians.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/model/decoder_kernels.h"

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

// Visible anchors are decoded in chunks of kChunkRows rows (products of a chunk stay in cache);
// the backward sums the shared weights' gradients per block of kBlockRows rows, then over the
// blocks in block order, so results do not depend on the threads.
constexpr int kChunkRows = 64;
constexpr int kBlockRows = 1024;

int Chunks(int rows, int size) { return (rows + size - 1) / size; }

// f(begin, end) for every chunk of `size` rows, in parallel.
template <typename F>
void ForEachChunk(int rows, int size, F&& f) {
  tbb::parallel_for(0, Chunks(rows, size), [&](int c) {
    const int begin = c * size;
    f(begin, std::min(rows, begin + size));
  });
}

// Row-major transpose of a row-major matrix.
template <typename S>
std::vector<S> Transposed(const RowMatrix<S>& m) {
  std::vector<S> t(size_t(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) t[size_t(c * m.rows() + r)] = m(r, c);
  return t;
}

// The hidden layer relu(x W1 + b1) of rows [begin, end), x with `in` columns.
template <typename S>
void HiddenRows(const MlpWeights<S>& w, const S* x, int begin, int end, S* hidden) {
  const int in = int(w.w1.rows()), H = int(w.w1.cols()), m = end - begin;
  MultiplyAdd(m, H, in, x + size_t(begin) * in, in, 1, w.w1.data(), H, hidden + size_t(begin) * H,
              H, false);
  decoder_kernels::AddBias(m, H, w.b1.data(), true, hidden + size_t(begin) * H, H);
}

// The output layer h W2 + b2 of m rows into out (m x out).
template <typename S>
void OutputRows(const MlpWeights<S>& w, const S* hidden, int m, S* out) {
  const int H = int(w.w2.rows()), O = int(w.w2.cols());
  MultiplyAdd(m, O, H, hidden, H, 1, w.w2.data(), O, out, O, false);
  decoder_kernels::AddBias(m, O, w.b2.data(), false, out, O);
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
  std::vector<uint8_t> inside_of(size_t(num_anchors), 0);
  ForEachChunk(num_anchors, 4096, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      const double* x = positions + 3 * i;
      const double* s = scaling + 6 * i;
      const double e[3] = {std::exp(s[0]), std::exp(s[1]), std::exp(s[2])};
      double reach = 0;
      for (int j = 0; j < k; ++j) {
        double r2 = 0;
        for (int a = 0; a < 3; ++a) {
          const double d = offsets[size_t(i) * 3 * k + 3 * j + a] * e[a];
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
      inside_of[size_t(i)] = inside;
    }
  });
  std::vector<int> visible;
  for (int i = 0; i < num_anchors; ++i)
    if (inside_of[size_t(i)]) visible.push_back(i);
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

  const int Ig = F + 4, Is = Fs + 3, H = sizes.hidden;
  geometry_input_.resize(size_t(n) * Ig);
  segmentation_input_.resize(segmentation ? size_t(n) * Is : 0);
  for (int d = 0; d < kNumDecoders; ++d) hidden_[d].resize(d < decoders ? size_t(n) * H : 0);
  opacity_.resize(size_t(n) * k);
  // Inputs, the hidden layers and the opacities, and per chunk the Gaussians it draws.
  std::vector<int> drawn(size_t(Chunks(n, kChunkRows)), 0);
  ForEachChunk(n, kChunkRows, [&](int begin, int end) {
    for (int r = begin; r < end; ++r) {
      const int i = visible_[r];
      const double* x = params[kPositionBlock] + 3 * i;
      S u[3];
      for (int a = 0; a < 3; ++a) u[a] = S(x[a]) - centre_[a];
      const S dist = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
      S* geometry = &geometry_input_[size_t(r) * Ig];
      for (int c = 0; c < F; ++c) geometry[c] = S(params[kFeatureBlock][size_t(i) * F + c]);
      for (int a = 0; a < 3; ++a) geometry[F + a] = u[a] / dist;
      geometry[F + 3] = dist;
      if (segmentation) {
        S* seg = &segmentation_input_[size_t(r) * Is];
        for (int c = 0; c < Fs; ++c) seg[c] = S(params[kSegmentationBlock][size_t(i) * Fs + c]);
        for (int a = 0; a < 3; ++a) seg[Fs + a] = S(x[a]);
      }
    }
    for (int d = 0; d < decoders; ++d)
      HiddenRows(decoders_[d],
                 d < kInstanceDecoder ? geometry_input_.data() : segmentation_input_.data(), begin,
                 end, hidden_[d].data());
    OutputRows(decoders_[kOpacityDecoder], &hidden_[kOpacityDecoder][size_t(begin) * H],
               end - begin, &opacity_[size_t(begin) * k]);
    int count = 0;
    for (size_t e = size_t(begin) * k; e < size_t(end) * k; ++e) count += opacity_[e] > S(0);
    drawn[size_t(begin / kChunkRows)] = count;
  });

  // Gaussians with positive opacity, in anchor order (so the layout does not depend on the
  // threads), then their attributes, chunks in parallel.
  const int C = 3 + (segmentation ? Di + Dh : 0);
  *out = NeuralGaussians<S>();
  out->channels = C;
  std::vector<int> first(drawn.size() + 1, 0);
  for (size_t c = 0; c < drawn.size(); ++c) first[c + 1] = first[c] + drawn[c];
  out->count = first.back();
  gaussian_of_.resize(size_t(n) * k);
  const size_t count = size_t(out->count);
  out->anchor.resize(count);
  out->slot.resize(count);
  out->opacity.resize(count);
  out->opacity_logits.resize(count);
  out->means.resize(3 * count);
  out->log_scales.resize(3 * count);
  out->rotations.resize(4 * count);
  out->values.resize(C * count);
  output_derivatives_.resize(7 * count);
  const int widths[kNumDecoders] = {k, 7 * k, 3 * k, k * Di, k * Dh};
  ForEachChunk(n, kChunkRows, [&](int begin, int end) {
    const int m = end - begin;
    std::vector<S> outputs[kNumDecoders];
    for (int d = kCovDecoder; d < decoders; ++d) {
      outputs[d].resize(size_t(m) * widths[d]);
      OutputRows(decoders_[d], &hidden_[d][size_t(begin) * H], m, outputs[d].data());
    }
    int q = first[size_t(begin / kChunkRows)];
    for (int r = begin; r < end; ++r) {
      const int i = visible_[r];
      const double* x = params[kPositionBlock] + 3 * i;
      const double* s = params[kScalingBlock] + 6 * i;
      const double* offsets = params[kOffsetsBlock] + size_t(i) * 3 * k;
      const size_t row = size_t(r - begin);
      for (int j = 0; j < k; ++j) {
        const S o = opacity_[size_t(r) * k + j];
        if (!(o > S(0))) {
          gaussian_of_[size_t(r) * k + j] = -1;
          continue;
        }
        gaussian_of_[size_t(r) * k + j] = q;
        S* derivative = &output_derivatives_[7 * size_t(q)];
        out->anchor[q] = i;
        out->slot[q] = j;
        out->opacity[q] = std::tanh(o);
        out->opacity_logits[q] = LogitOfTanh(o);
        derivative[0] = LogitOfTanhDerivative(o);
        for (int a = 0; a < 3; ++a)
          out->means[3 * size_t(q) + a] = S(x[a]) + S(offsets[3 * j + a]) * S(std::exp(s[a]));
        const S* cov = &outputs[kCovDecoder][row * 7 * k + 7 * j];
        // log(exp(s) sigmoid(v)) = s + log sigmoid(v) = s - softplus(-v).
        for (int a = 0; a < 3; ++a) {
          out->log_scales[3 * size_t(q) + a] = S(s[3 + a]) - Softplus(-cov[a]);
          derivative[1 + a] = Sigmoid(-cov[a]);
        }
        for (int a = 0; a < 4; ++a) out->rotations[4 * size_t(q) + a] = cov[3 + a];
        S* value = &out->values[size_t(q) * C];
        for (int c = 0; c < 3; ++c) {
          const S y = Sigmoid(outputs[kColorDecoder][row * 3 * k + 3 * j + c]);
          value[c] = y;
          derivative[4 + c] = y * (S(1) - y);
        }
        if (segmentation) {
          for (int c = 0; c < Di; ++c)
            value[3 + c] = outputs[kInstanceDecoder][row * k * Di + j * Di + c];
          for (int c = 0; c < Dh; ++c)
            value[3 + Di + c] = outputs[kHierarchicalDecoder][row * k * Dh + j * Dh + c];
        }
        ++q;
      }
    }
  });
}

template <typename S>
void NeuralGaussianDecoder<S>::Backward(const NeuralGaussianGradients<S>& g, double** grads) const {
  const AnchorModelOptions& z = sizes_;
  const int k = z.num_offsets, F = z.feature_dim, Fs = z.segmentation_dim, Di = z.instance_dim,
            Dh = z.hierarchical_dim, H = z.hidden, Ig = F + 4, Is = Fs + 3;
  const int n = static_cast<int>(visible_.size());
  const int C = 3 + (segmentation_ ? Di + Dh : 0);
  const double* const* params = parameters_;
  const int per_anchor_cols[kFirstDecoderBlock] = {3, 3 * k, F, 6, Fs};
  // Rows of anchors outside the view are zero; the visible anchors' rows are written below.
  for (int b = 0; b < kFirstDecoderBlock; ++b) {
    if (!grads[b]) continue;
    const size_t cols = size_t(per_anchor_cols[b]);
    int next = 0;
    for (int r = 0; r <= n; ++r) {
      const int stop = r < n ? visible_[r] : num_anchors_;
      std::fill(grads[b] + size_t(next) * cols, grads[b] + size_t(stop) * cols, 0.0);
      next = stop + 1;
    }
  }

  const int decoders = segmentation_ ? kNumDecoders : kInstanceDecoder;
  const std::vector<MlpShape> shapes = AnchorModel::DecoderShapes(z);
  // Layout of one block's weight-gradient partial: per decoder w1, b1, w2, b2.
  size_t offset[kNumDecoders + 1] = {0};
  std::vector<S> w1t[kNumDecoders], w2t[kNumDecoders];
  for (int d = 0; d < kNumDecoders; ++d) {
    const MlpShape& s = shapes[d];
    offset[d + 1] =
        offset[d] + (d < decoders ? size_t(s.in + 1) * s.hidden + size_t(s.hidden + 1) * s.out : 0);
    if (d < decoders) {
      w1t[d] = Transposed(decoders_[d].w1);
      w2t[d] = Transposed(decoders_[d].w2);
    }
  }
  const size_t P = offset[kNumDecoders];
  std::vector<S> partial(size_t(Chunks(n, kBlockRows)) * P, S(0));
  auto at = [](const S* p, size_t i) { return p ? p[i] : S(0); };

  ForEachChunk(n, kBlockRows, [&](int block_begin, int block_end) {
    S* part = &partial[size_t(block_begin / kBlockRows) * P];
    std::vector<S> d_out[kNumDecoders];
    for (int d = 0; d < decoders; ++d) d_out[d].resize(size_t(kChunkRows) * shapes[d].out);
    std::vector<S> d_hidden(size_t(kChunkRows) * H), d_geometry(size_t(kChunkRows) * Ig),
        d_segmentation(size_t(kChunkRows) * Is, S(0));
    std::vector<double> d_offsets(size_t(kChunkRows) * 3 * k), d_scaling(size_t(kChunkRows) * 6),
        d_position(size_t(kChunkRows) * 3);
    for (int begin = block_begin; begin < block_end; begin += kChunkRows) {
      const int end = std::min(block_end, begin + kChunkRows), m = end - begin;
      // dL/d(decoder outputs) and the direct gradients of offsets, scaling and position.
      for (int d = 0; d < decoders; ++d) std::fill(d_out[d].begin(), d_out[d].end(), S(0));
      std::fill(d_offsets.begin(), d_offsets.end(), 0.0);
      std::fill(d_scaling.begin(), d_scaling.end(), 0.0);
      std::fill(d_position.begin(), d_position.end(), 0.0);
      for (int r = begin; r < end; ++r) {
        const int i = visible_[r];
        const size_t row = size_t(r - begin);
        const double* s = params[kScalingBlock] + 6 * i;
        const double* offsets = params[kOffsetsBlock] + size_t(i) * 3 * k;
        for (int j = 0; j < k; ++j) {
          const int q = gaussian_of_[size_t(r) * k + j];
          if (q < 0) continue;  // dropped: no gradient, as Scaffold-GS's mask
          const S* derivative = &output_derivatives_[7 * size_t(q)];
          d_out[kOpacityDecoder][row * k + j] = at(g.opacity_logits, q) * derivative[0];
          for (int a = 0; a < 3; ++a) {
            const S dm = at(g.means, 3 * size_t(q) + a), e = S(std::exp(s[a]));
            d_offsets[row * 3 * k + 3 * j + a] = double(dm * e);
            d_scaling[row * 6 + a] += double(dm * S(offsets[3 * j + a]) * e);
            d_position[row * 3 + a] += double(dm);
            const S dls = at(g.log_scales, 3 * size_t(q) + a);
            d_scaling[row * 6 + 3 + a] += double(dls);
            d_out[kCovDecoder][row * 7 * k + 7 * j + a] = dls * derivative[1 + a];
          }
          for (int a = 0; a < 4; ++a)
            d_out[kCovDecoder][row * 7 * k + 7 * j + 3 + a] = at(g.rotations, 4 * size_t(q) + a);
          const S* dv = g.values ? g.values + size_t(q) * C : nullptr;
          for (int c = 0; c < 3; ++c)
            d_out[kColorDecoder][row * 3 * k + 3 * j + c] = at(dv, c) * derivative[4 + c];
          if (segmentation_) {
            for (int c = 0; c < Di; ++c)
              d_out[kInstanceDecoder][row * k * Di + j * Di + c] = at(dv, 3 + c);
            for (int c = 0; c < Dh; ++c)
              d_out[kHierarchicalDecoder][row * k * Dh + j * Dh + c] = at(dv, 3 + Di + c);
          }
        }
      }
      // Through each decoder: its weights' gradients into the block's partial, and dL/d(input).
      for (int d = 0; d < decoders; ++d) {
        const MlpShape& sh = shapes[d];
        const int I = sh.in, O = sh.out;
        const bool geometric = d < kInstanceDecoder;
        const S* x =
            (geometric ? geometry_input_.data() : segmentation_input_.data()) + size_t(begin) * I;
        const S* h = &hidden_[d][size_t(begin) * H];
        S* gw1 = part + offset[d];
        S* gb1 = gw1 + size_t(I) * H;
        S* gw2 = gb1 + H;
        S* gb2 = gw2 + size_t(H) * O;
        const S* dy = d_out[d].data();
        MultiplyAdd(H, O, m, h, 1, H, dy, O, gw2, O, true);
        decoder_kernels::AddColumnSums(m, O, dy, O, gb2);
        // ReLU passes the gradient where the unit was active (hidden > 0), as torch's ReLU
        // backward.
        MultiplyAdd(m, H, O, dy, O, 1, w2t[d].data(), H, d_hidden.data(), H, false);
        decoder_kernels::KeepActiveAndSum(m, H, h, H, d_hidden.data(), H, gb1);
        MultiplyAdd(I, H, m, x, 1, I, d_hidden.data(), H, gw1, H, true);
        MultiplyAdd(m, I, H, d_hidden.data(), H, 1, w1t[d].data(), I,
                    (geometric ? d_geometry : d_segmentation).data(), I,
                    d != kOpacityDecoder && d != kInstanceDecoder);
      }
      for (int r = begin; r < end; ++r) {
        const int i = visible_[r];
        const size_t row = size_t(r - begin);
        const S* dg = &d_geometry[row * Ig];
        const S* ds = &d_segmentation[row * Is];
        if (grads[kOffsetsBlock])
          std::copy_n(&d_offsets[row * 3 * k], 3 * k, grads[kOffsetsBlock] + size_t(i) * 3 * k);
        if (grads[kScalingBlock])
          std::copy_n(&d_scaling[row * 6], 6, grads[kScalingBlock] + 6 * size_t(i));
        if (grads[kFeatureBlock])
          for (int c = 0; c < F; ++c) grads[kFeatureBlock][size_t(i) * F + c] = double(dg[c]);
        if (grads[kSegmentationBlock])
          for (int c = 0; c < Fs; ++c)
            grads[kSegmentationBlock][size_t(i) * Fs + c] = segmentation_ ? double(ds[c]) : 0.0;
        if (!grads[kPositionBlock]) continue;
        // dir = u / |u|, dist = |u| with u = x - centre: d dir = (I - dir dirᵀ) du / |u|,
        // d dist = dirᵀ du.
        const S* geometry = &geometry_input_[size_t(r) * Ig];
        const S dist = geometry[F + 3];
        S dir[3], d_dir[3], dot = 0;
        for (int a = 0; a < 3; ++a) {
          dir[a] = geometry[F + a];
          d_dir[a] = dg[F + a];
          dot += dir[a] * d_dir[a];
        }
        for (int a = 0; a < 3; ++a) {
          S dx = (d_dir[a] - dir[a] * dot) / dist + dg[F + 3] * dir[a];
          if (segmentation_) dx += ds[Fs + a];
          grads[kPositionBlock][3 * size_t(i) + a] = d_position[row * 3 + a] + double(dx);
        }
      }
    }
  });

  // The shared weights: the blocks' partials summed in block order.
  std::vector<S> total(P, S(0));
  for (size_t b = 0; b < partial.size() / std::max<size_t>(P, 1); ++b)
    for (size_t e = 0; e < P; ++e) total[e] += partial[b * P + e];
  for (int d = 0; d < kNumDecoders; ++d) {
    double* const* block = grads + kFirstDecoderBlock + 4 * d;
    const MlpShape& s = shapes[d];
    const size_t sizes[4] = {size_t(s.in) * s.hidden, size_t(s.hidden), size_t(s.hidden) * s.out,
                             size_t(s.out)};
    size_t e = offset[d];
    for (int t = 0; t < 4; ++t) {
      if (block[t]) {
        if (d < decoders)
          for (size_t v = 0; v < sizes[t]; ++v) block[t][v] = double(total[e + v]);
        else  // not decoded for this view: no influence
          std::fill_n(block[t], sizes[t], 0.0);
      }
      if (d < decoders) e += sizes[t];
    }
  }
}

template class NeuralGaussianDecoder<float>;
template class NeuralGaussianDecoder<double>;

}  // namespace sg
