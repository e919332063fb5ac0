#include "core/model/gaussian_model.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <array>
#include <map>

#include "core/error.h"

namespace sg {
namespace {

constexpr double kShC0 = 0.28209479177387814;
double Logit(double p) { return std::log(p / (1 - p)); }
double Sigmoid(double x) { return 1 / (1 + std::exp(-x)); }
int ShRest(int degree) { return 3 * ((degree + 1) * (degree + 1) - 1); }

// Mean squared distance to the 3 nearest other points, on a uniform grid (points are many).
std::vector<double> MeanSquaredNeighbourDistance(const std::vector<Eigen::Vector3f>& points) {
  const int n = static_cast<int>(points.size());
  std::vector<double> out(n, 1e-7);
  if (n < 2) return out;
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double volume = std::max(1e-12, double((hi - lo).prod()));
  const float cell = std::max(1e-6f, static_cast<float>(std::cbrt(volume * 4.0 / n)));
  auto key = [&](const Eigen::Vector3f& p, int axis) {
    return static_cast<int64_t>(std::floor((p[axis] - lo[axis]) / cell));
  };
  std::map<std::array<int64_t, 3>, std::vector<int>> grid;
  for (int i = 0; i < n; ++i) grid[{key(points[i], 0), key(points[i], 1), key(points[i], 2)}].push_back(i);
  for (int i = 0; i < n; ++i) {
    std::array<double, 3> best{1e30, 1e30, 1e30};
    const std::array<int64_t, 3> c{key(points[i], 0), key(points[i], 1), key(points[i], 2)};
    for (int radius = 1; radius <= 4 && best[2] > double(radius - 1) * cell * (radius - 1) * cell; ++radius) {
      std::fill(best.begin(), best.end(), 1e30);
      for (int64_t dx = -radius; dx <= radius; ++dx)
        for (int64_t dy = -radius; dy <= radius; ++dy)
          for (int64_t dz = -radius; dz <= radius; ++dz) {
            const auto it = grid.find({c[0] + dx, c[1] + dy, c[2] + dz});
            if (it == grid.end()) continue;
            for (int j : it->second) {
              if (j == i) continue;
              const double d2 = (points[i] - points[j]).squaredNorm();
              if (d2 < best[2]) {
                best[2] = d2;
                std::sort(best.begin(), best.end());
              }
            }
          }
    }
    double sum = 0;
    int found = 0;
    for (double b : best)
      if (b < 1e29) sum += b, ++found;
    out[i] = std::max(1e-7, found ? sum / found : 1e-7);
  }
  return out;
}

}  // namespace

std::vector<std::string> GaussianModel::TensorNames(int max_sh_degree) {
  std::vector<std::string> names = {kMeans, kLogScales, kRotations, kOpacity, kShDc};
  if (max_sh_degree > 0) names.push_back(kShRest);
  return names;
}

int GaussianModel::Count(const ParameterStore& store) { return store.Get(kOpacity).rows; }

void GaussianModel::Initialize(ParameterStore* store, const std::vector<Eigen::Vector3f>& points,
                               const std::vector<Eigen::Vector3f>& colors, int max_sh_degree) {
  if (points.empty()) throw Error("Gaussian model", "no points to initialise from");
  if (colors.size() != points.size()) throw Error("Gaussian model", "points and colours differ in count");
  const int n = static_cast<int>(points.size());
  const std::vector<double> dist2 = MeanSquaredNeighbourDistance(points);
  std::vector<double> means, scales, rotations, opacity, dc;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      means.push_back(points[i][k]);
      scales.push_back(std::log(std::sqrt(dist2[i])));
      dc.push_back((colors[i][k] - 0.5) / kShC0);
    }
    for (double q : {1.0, 0.0, 0.0, 0.0}) rotations.push_back(q);
    opacity.push_back(Logit(0.1));
  }
  store->Add(kMeans, n, 3, means);
  store->Add(kLogScales, n, 3, scales);
  store->Add(kRotations, n, 4, rotations);
  store->Add(kOpacity, n, 1, opacity);
  store->Add(kShDc, n, 3, dc);
  if (max_sh_degree > 0) store->Add(kShRest, n, ShRest(max_sh_degree));
}

GaussianCloud GaussianModel::ToCloud(const ParameterStore& store, int max_sh_degree) {
  GaussianCloud c;
  c.sh_degree = max_sh_degree;
  const int n = Count(store), rest = ShRest(max_sh_degree) / 3;
  auto copy = [&](const char* name, std::vector<float>* to) {
    const TensorView t = store.Get(name);
    to->assign(t.data, t.data + t.size());
  };
  copy(kMeans, &c.positions);
  copy(kLogScales, &c.log_scales);
  copy(kRotations, &c.rotations);
  copy(kOpacity, &c.opacity_logits);
  copy(kShDc, &c.sh_dc);
  c.normals.assign(size_t(3) * n, 0.0f);
  // Our rest coefficients are (K-1) x 3 per Gaussian; the PLY's f_rest is channel-major 3 x (K-1).
  c.sh_rest.assign(size_t(3) * rest * n, 0.0f);
  if (rest > 0) {
    const TensorView t = store.Get(kShRest);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < rest; ++k)
        for (int ch = 0; ch < 3; ++ch)
          c.sh_rest[size_t(i) * 3 * rest + ch * rest + k] = static_cast<float>(t.at(i, 3 * k + ch));
  }
  return c;
}

void GaussianModel::FromCloud(ParameterStore* store, const GaussianCloud& c) {
  c.Validate("Gaussian cloud");
  const int n = static_cast<int>(c.size()), rest = ShRest(c.sh_degree) / 3;
  auto add = [&](const char* name, int cols, const std::vector<float>& from) {
    store->Add(name, n, cols, std::vector<double>(from.begin(), from.end()));
  };
  add(kMeans, 3, c.positions);
  add(kLogScales, 3, c.log_scales);
  add(kRotations, 4, c.rotations);
  add(kOpacity, 1, c.opacity_logits);
  add(kShDc, 3, c.sh_dc);
  if (rest > 0) {
    std::vector<double> values(size_t(3) * rest * n);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < rest; ++k)
        for (int ch = 0; ch < 3; ++ch)
          values[size_t(i) * 3 * rest + 3 * k + ch] = c.sh_rest[size_t(i) * 3 * rest + ch * rest + k];
    store->Add(kShRest, n, 3 * rest, values);
  }
}

DensifyResult DensifyAndPrune(ParameterStore* store, const std::vector<double>& mean_grad,
                              const DensifyOptions& o, std::mt19937_64& rng) {
  const int n = GaussianModel::Count(*store);
  if (static_cast<int>(mean_grad.size()) != n) throw Error("densify", "gradient statistics do not match the Gaussians");
  std::vector<std::string> names;
  for (const std::string& name : store->Names()) names.push_back(name);
  const TensorView scales = store->Get(GaussianModel::kLogScales);
  auto max_scale = [&](int i) {
    return std::exp(std::max({scales.at(i, 0), scales.at(i, 1), scales.at(i, 2)}));
  };
  DensifyResult result;
  std::vector<int> clone, split;
  for (int i = 0; i < n; ++i) {
    if (!(mean_grad[i] >= o.grad_threshold)) continue;
    (max_scale(i) <= o.percent_dense * o.scene_extent ? clone : split).push_back(i);
  }
  // New rows: clones copy their source; each split source yields two samples drawn from its own
  // Gaussian, with scales divided by 1.6 (3DGS: 0.8 x N, N = 2).
  std::normal_distribution<double> normal(0, 1);
  std::map<std::string, std::vector<double>> appended;
  for (const std::string& name : names) {
    const TensorView t = store->Get(name);
    std::vector<double>& rows = appended[name];
    for (int i : clone) rows.insert(rows.end(), &t.data[int64_t(i) * t.cols], &t.data[int64_t(i + 1) * t.cols]);
  }
  const TensorView means = store->Get(GaussianModel::kMeans), rotations = store->Get(GaussianModel::kRotations);
  for (int i : split) {
    Eigen::Quaterniond q(rotations.at(i, 0), rotations.at(i, 1), rotations.at(i, 2), rotations.at(i, 3));
    const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
    for (int sample = 0; sample < 2; ++sample) {
      Eigen::Vector3d offset;
      for (int k = 0; k < 3; ++k) offset[k] = normal(rng) * std::exp(scales.at(i, k));
      const Eigen::Vector3d m = R * offset + Eigen::Vector3d(means.at(i, 0), means.at(i, 1), means.at(i, 2));
      for (const std::string& name : names) {
        const TensorView t = store->Get(name);
        std::vector<double>& rows = appended[name];
        if (name == GaussianModel::kMeans) {
          rows.insert(rows.end(), {m[0], m[1], m[2]});
        } else if (name == GaussianModel::kLogScales) {
          for (int k = 0; k < 3; ++k) rows.push_back(t.at(i, k) - std::log(1.6));
        } else {
          rows.insert(rows.end(), &t.data[int64_t(i) * t.cols], &t.data[int64_t(i + 1) * t.cols]);
        }
      }
    }
  }
  const int added = static_cast<int>(clone.size() + 2 * split.size());
  for (const std::string& name : names) store->AppendRows(name, appended[name].data(), added);
  result.cloned = static_cast<int>(clone.size());
  result.split = static_cast<int>(split.size());

  // Prune: split sources, low opacity, and (after a reset) world-space giants.
  std::vector<bool> remove(static_cast<size_t>(n + added), false);
  for (int i : split) remove[i] = true;
  const TensorView opacity = store->Get(GaussianModel::kOpacity);
  const TensorView new_scales = store->Get(GaussianModel::kLogScales);
  for (int i = 0; i < n + added; ++i) {
    if (Sigmoid(opacity.at(i, 0)) < o.min_opacity) remove[i] = true;
    if (o.prune_large) {
      const double s = std::exp(std::max({new_scales.at(i, 0), new_scales.at(i, 1), new_scales.at(i, 2)}));
      if (s > 0.1 * o.scene_extent) remove[i] = true;
    }
  }
  std::vector<int> keep;
  for (int i = 0; i < n + added; ++i)
    if (!remove[i]) keep.push_back(i);
  result.pruned = n + added - static_cast<int>(keep.size());
  if (result.pruned > 0)
    for (const std::string& name : names) store->KeepRows(name, keep);
  return result;
}

void ResetOpacity(ParameterStore* store, const std::vector<std::string>& moment_keys) {
  const int index = store->Index(GaussianModel::kOpacity);
  const TensorView t = store->Get(index);
  const double cap = Logit(0.01);
  for (int i = 0; i < t.rows; ++i) t.at(i, 0) = std::min(t.at(i, 0), cap);
  for (const std::string& key : moment_keys) {
    double* m = store->Companion(index, key);
    std::fill(m, m + t.size(), 0.0);
  }
}

}  // namespace sg
