#include "core/model/anchor_growing.h"

#include <array>
#include <cmath>
#include <map>
#include <set>

#include "core/config/config.h"
#include "core/model/anchor_model.h"

namespace sg {
namespace {

constexpr const char* kOpacity = "stats.opacity";
constexpr const char* kVisits = "stats.visits";
constexpr const char* kGradient = "stats.gradient";
constexpr const char* kCount = "stats.count";

using GridKey = std::array<int64_t, 3>;
GridKey Cell(const double* p, double size) {
  return {std::llround(p[0] / size), std::llround(p[1] / size), std::llround(p[2] / size)};
}

}  // namespace

void AccumulateAnchorStatistics(ParameterStore* store, const AnchorViewStatistics& v) {
  const int positions = store->Index(AnchorModel::kPosition),
            offsets = store->Index(AnchorModel::kOffsets);
  const int k = store->Get(offsets).cols / 3;
  double* opacity = store->Companion(positions, kOpacity, 1);
  double* visits = store->Companion(positions, kVisits, 1);
  double* gradient = store->Companion(offsets, kGradient, k);
  double* count = store->Companion(offsets, kCount, k);
  for (int a : *v.visible_anchors) visits[a] += 1;
  for (size_t g = 0; g < v.anchor->size(); ++g) {
    const int a = (*v.anchor)[g], j = (*v.slot)[g];
    opacity[a] += std::max(0.0f, (*v.opacity)[g]);
    if (!(*v.drawn)[g]) continue;
    gradient[size_t(a) * k + j] += (*v.mean2d_gradient)[g];
    count[size_t(a) * k + j] += 1;
  }
}

AnchorAdjustResult AdjustAnchors(ParameterStore* store, const AnchorAdjustOptions& o,
                                 std::mt19937_64& rng) {
  const int positions = store->Index(AnchorModel::kPosition),
            offsets = store->Index(AnchorModel::kOffsets);
  const int n0 = store->Get(positions).rows, k = store->Get(offsets).cols / 3;
  const double min_count = 0.5 * o.min_visits;
  AnchorAdjustResult result;

  // Mean gradient per slot, and which slots have enough draws to be judged.
  std::vector<double> mean_gradient(size_t(n0) * k, 0.0);
  std::vector<uint8_t> judged(size_t(n0) * k, 0);
  {
    const double* gradient = store->Companion(offsets, kGradient, k);
    const double* count = store->Companion(offsets, kCount, k);
    for (size_t s = 0; s < mean_gradient.size(); ++s) {
      mean_gradient[s] = count[s] > 0 ? gradient[s] / count[s] : 0.0;
      judged[s] = count[s] > min_count;
    }
  }

  // Growing, level by level; each level sees the anchors the previous ones added.
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const std::vector<std::string> features = {AnchorModel::kFeature, AnchorModel::kSegmentation};
  for (int level = 0; level < o.levels; ++level) {
    const double threshold = o.grad_threshold * std::pow(2.0, level);
    const double cell = o.voxel_size * std::floor(16.0 / std::pow(4.0, level));
    if (!(cell > 0)) break;
    const TensorView x = store->Get(positions), off = store->Get(offsets),
                     scaling = store->Get(AnchorModel::kScaling);
    std::set<GridKey> occupied;
    for (int a = 0; a < x.rows; ++a) occupied.insert(Cell(&x.at(a, 0), cell));
    // New cell -> the source slots that fall in it (slots of the anchors present at the start).
    std::map<GridKey, std::vector<int>> sources;
    for (int s = 0; s < n0 * k; ++s) {
      const bool candidate = judged[s] && mean_gradient[s] >= threshold;
      if (!(uniform(rng) > std::pow(0.5, level + 1)) || !candidate)
        continue;  // draw for every slot
      const int a = s / k, j = s % k;
      double p[3];
      for (int d = 0; d < 3; ++d)
        p[d] = x.at(a, d) + off.at(a, 3 * j + d) * std::exp(scaling.at(a, d));
      const GridKey key = Cell(p, cell);
      if (!occupied.count(key)) sources[key].push_back(a);
    }
    if (sources.empty()) continue;
    const int added = static_cast<int>(sources.size());
    std::vector<double> new_x, new_scaling;
    std::map<std::string, std::vector<double>> new_features;
    for (const auto& [key, from] : sources) {
      for (int d = 0; d < 3; ++d) new_x.push_back(double(key[d]) * cell);
      for (int d = 0; d < 6; ++d) new_scaling.push_back(std::log(cell));
      for (const std::string& name : features) {
        const TensorView f = store->Get(name);
        for (int c = 0; c < f.cols; ++c) {
          double m = -1e300;
          for (int a : from) m = std::max(m, f.at(a, c));
          new_features[name].push_back(m);
        }
      }
    }
    store->AppendRows(AnchorModel::kPosition, new_x);
    store->AppendRows(AnchorModel::kOffsets, std::vector<double>(size_t(added) * 3 * k, 0.0));
    store->AppendRows(AnchorModel::kScaling, new_scaling);
    for (const std::string& name : features) store->AppendRows(name, new_features[name]);
    result.grown += added;
  }

  // Reset the slot statistics that were judged (new anchors' rows are zero already).
  {
    double* gradient = store->Companion(offsets, kGradient, k);
    double* count = store->Companion(offsets, kCount, k);
    for (size_t s = 0; s < judged.size(); ++s)
      if (judged[s]) gradient[s] = count[s] = 0;
  }
  // Pruning: anchors seen often enough whose Gaussians stayed nearly transparent.
  const int n = store->Get(positions).rows;
  double* opacity = store->Companion(positions, kOpacity, 1);
  double* visits = store->Companion(positions, kVisits, 1);
  std::vector<int> kept;
  for (int a = 0; a < n; ++a) {
    const bool seen = visits[a] > o.min_visits;
    const bool prune = seen && opacity[a] < o.min_opacity * visits[a];
    if (seen) opacity[a] = visits[a] = 0;
    if (!prune) kept.push_back(a);
  }
  if (static_cast<int>(kept.size()) < n) {
    for (const std::string& name : AnchorModel::PerAnchorTensors()) store->KeepRows(name, kept);
    result.pruned = n - static_cast<int>(kept.size());
  }
  return result;
}

AnchorAdjustOptions AnchorAdjustOptions::FromConfig(const Config& config, double voxel_size) {
  AnchorAdjustOptions o;
  o.voxel_size = voxel_size;
  o.grad_threshold = config.GetDouble("stage1.densify_grad_threshold");
  o.levels = static_cast<int>(config.GetInt("stage1.densify_levels"));
  o.min_opacity = config.GetDouble("stage1.prune_min_opacity");
  o.min_visits = static_cast<int>(config.GetInt("stage1.prune_min_visits"));
  return o;
}

}  // namespace sg
