#include "core/model/gaussian_model.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "core/config/config.h"
#include "core/error.h"
#include "core/spatial/point_index.h"

namespace sg {
namespace {

constexpr double kShC0 = 0.28209479177387814;
double Logit(double p) { return std::log(p / (1 - p)); }
double Sigmoid(double x) { return 1 / (1 + std::exp(-x)); }
int ShRest(int degree) { return 3 * ((degree + 1) * (degree + 1) - 1); }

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
  if (colors.size() != points.size())
    throw Error("Gaussian model", "points and colours differ in count");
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
          values[size_t(i) * 3 * rest + 3 * k + ch] =
              c.sh_rest[size_t(i) * 3 * rest + ch * rest + k];
    store->Add(kShRest, n, 3 * rest, values);
  }
}

DensifyResult DensifyAndPrune(ParameterStore* store, const std::vector<double>& mean_grad,
                              const DensifyOptions& o, std::mt19937_64& rng) {
  const int n = GaussianModel::Count(*store);
  if (static_cast<int>(mean_grad.size()) != n)
    throw Error("densify", "gradient statistics do not match the Gaussians");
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
    for (int i : clone)
      rows.insert(rows.end(), &t.data[int64_t(i) * t.cols], &t.data[int64_t(i + 1) * t.cols]);
  }
  const TensorView means = store->Get(GaussianModel::kMeans),
                   rotations = store->Get(GaussianModel::kRotations);
  for (int i : split) {
    Eigen::Quaterniond q(rotations.at(i, 0), rotations.at(i, 1), rotations.at(i, 2),
                         rotations.at(i, 3));
    const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
    for (int sample = 0; sample < 2; ++sample) {
      Eigen::Vector3d offset;
      for (int k = 0; k < 3; ++k) offset[k] = normal(rng) * std::exp(scales.at(i, k));
      const Eigen::Vector3d m =
          R * offset + Eigen::Vector3d(means.at(i, 0), means.at(i, 1), means.at(i, 2));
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
      const double s =
          std::exp(std::max({new_scales.at(i, 0), new_scales.at(i, 1), new_scales.at(i, 2)}));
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

DensifyOptions DensifyOptions::FromConfig(const Config& config, double scene_extent) {
  DensifyOptions o;
  o.grad_threshold = config.GetDouble("gaussians.densify_grad_threshold");
  o.percent_dense = config.GetDouble("gaussians.percent_dense");
  o.min_opacity = config.GetDouble("gaussians.prune_opacity");
  o.scene_extent = scene_extent;
  return o;
}

}  // namespace sg
