#include "core/model/superg_set.h"

#include <algorithm>
#include <numeric>
#include <queue>
#include <set>
#include <tuple>

#include "core/config/config.h"
#include "core/error.h"
#include "core/model/anchor_model.h"
#include "core/model/superg_graph.h"
#include "core/spatial/point_index.h"

namespace sg {
namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int a) { return parent[a] == a ? a : parent[a] = Find(parent[a]); }
  void Join(int a, int b) {
    a = Find(a), b = Find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Links each of `members` to its k nearest among them when `similar` says so; returns a component
// label per member, numbered in order of first appearance.
template <typename Similar>
std::vector<int> Components(const RowMatrix<float>& centres, const std::vector<int>& members, int k,
                            Similar similar) {
  std::vector<Eigen::Vector3f> points;
  for (int j : members) points.push_back(centres.row(j).transpose());
  const PointIndex index(points);
  UnionFind sets(static_cast<int>(members.size()));
  std::vector<int> ids;
  std::vector<float> d2;
  for (size_t a = 0; a < members.size(); ++a) {
    index.KNearest(points[a], k + 1, &ids, &d2);  // the first is usually the SuperG itself
    for (int b : ids)
      if (b != static_cast<int>(a) && similar(members[a], members[b]))
        sets.Join(static_cast<int>(a), b);
  }
  std::vector<int> label(members.size()), number(members.size(), -1);
  int next = 0;
  for (size_t a = 0; a < members.size(); ++a) {
    const int root = sets.Find(static_cast<int>(a));
    if (number[root] < 0) number[root] = next++;
    label[a] = number[root];
  }
  return label;
}

// The kNN edges (by centre) among `members`, as member indices a < b.
std::vector<std::pair<int, int>> KnnEdges(const RowMatrix<float>& centres,
                                          const std::vector<int>& members, int k) {
  std::vector<Eigen::Vector3f> points;
  for (int j : members) points.push_back(centres.row(j).transpose());
  const PointIndex index(points);
  std::vector<std::pair<int, int>> edges;
  std::vector<int> ids;
  std::vector<float> d2;
  for (size_t a = 0; a < members.size(); ++a) {
    index.KNearest(points[a], k + 1, &ids, &d2);
    for (int b : ids)
      if (b != static_cast<int>(a)) edges.emplace_back(std::min<int>(a, b), std::max<int>(a, b));
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

// Average linkage on the kNN graph: the adjacent pair of groups whose mean features (weighted
// by anchor counts) have the highest cosine merge, while that cosine is > tau. A SuperG that
// straddles two objects joins one of them but no longer links them, as it does under
// single linkage. Ties break by the lower group ids, so the result is deterministic.
std::vector<int> MeanLinkage(const RowMatrix<float>& centres, const std::vector<int>& members,
                             int k, const RowMatrix<float>& features,
                             const std::vector<int>& weight, double tau) {
  const int n = static_cast<int>(members.size());
  RowMatrix<double> sum(n, features.cols());
  for (int a = 0; a < n; ++a)
    sum.row(a) = double(weight[members[a]]) * features.row(members[a]).cast<double>();
  std::vector<std::set<int>> adjacent(n);
  for (const auto& [a, b] : KnnEdges(centres, members, k))
    adjacent[a].insert(b), adjacent[b].insert(a);
  std::vector<int> version(n, 0);
  UnionFind sets(n);
  struct Candidate {
    double cosine;
    int a, b, version_a, version_b;
    bool operator<(const Candidate& o) const {
      return cosine != o.cosine ? cosine < o.cosine : std::tie(o.a, o.b) < std::tie(a, b);
    }
  };
  auto cosine = [&](int a, int b) {
    return sum.row(a).dot(sum.row(b)) / std::max(sum.row(a).norm() * sum.row(b).norm(), 1e-300);
  };
  std::priority_queue<Candidate> queue;
  for (int a = 0; a < n; ++a)
    for (int b : adjacent[a])
      if (a < b) queue.push({cosine(a, b), a, b, 0, 0});
  while (!queue.empty()) {
    const Candidate c = queue.top();
    queue.pop();
    if (c.cosine <= tau) break;
    if (version[c.a] != c.version_a || version[c.b] != c.version_b) continue;  // stale
    // Merge b into a (a < b keeps the lower id as the representative).
    sum.row(c.a) += sum.row(c.b);
    sets.Join(c.a, c.b);
    ++version[c.a];
    version[c.b] = -1;
    adjacent[c.a].erase(c.b);
    for (int x : adjacent[c.b]) {
      if (x == c.a) continue;
      adjacent[x].erase(c.b);
      adjacent[x].insert(c.a);
      adjacent[c.a].insert(x);
    }
    adjacent[c.b].clear();
    for (int x : adjacent[c.a]) {
      const int lo = std::min(c.a, x), hi = std::max(c.a, x);
      queue.push({cosine(lo, hi), lo, hi, version[lo], version[hi]});
    }
  }
  std::vector<int> label(n), number(n, -1);
  int next = 0;
  for (int a = 0; a < n; ++a) {
    const int root = sets.Find(a);
    if (number[root] < 0) number[root] = next++;
    label[a] = number[root];
  }
  return label;
}

RowMatrix<float> SlotMeanNormalised(const RowMatrix<float>& per_slot,
                                    const RowMatrix<float>& weight) {
  const int k = static_cast<int>(weight.cols()), dim = static_cast<int>(per_slot.cols()) / k;
  RowMatrix<float> out = RowMatrix<float>::Zero(per_slot.rows(), dim);
  for (int i = 0; i < out.rows(); ++i) {
    for (int j = 0; j < k; ++j) out.row(i) += weight(i, j) * per_slot.block(i, j * dim, 1, dim);
    out.row(i) /= std::max(out.row(i).norm(), 1e-12f);
  }
  return out;
}

MlpWeights<float> Decoder(const ParameterStore& store, const char* name) {
  std::vector<const double*> tensors;
  for (const std::string& t : MlpTensorNames(name)) tensors.push_back(store.Get(t).data);
  return MlpWeights<float>(ReadMlpShape(store, name), tensors.data());
}

// Mean over the viewpoints of max(0, tanh(opacity)) per slot (N x k); all ones without viewpoints.
RowMatrix<float> SlotWeights(const ParameterStore& store,
                             const std::vector<Eigen::Vector3d>& viewpoints) {
  const TensorView x = store.Get(AnchorModel::kPosition), fg = store.Get(AnchorModel::kFeature);
  const int n = x.rows, k = store.Get(AnchorModel::kOffsets).cols / 3;
  if (viewpoints.empty()) return RowMatrix<float>::Ones(n, k);
  const MlpWeights<float> opacity = Decoder(store, AnchorModel::kMlpOpacity);
  RowMatrix<float> weight = RowMatrix<float>::Zero(n, k), input(n, fg.cols + 4), y, hidden;
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < fg.cols; ++c) input(i, c) = static_cast<float>(fg.at(i, c));
  for (const Eigen::Vector3d& centre : viewpoints) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d u = Eigen::Vector3d(x.at(i, 0), x.at(i, 1), x.at(i, 2)) - centre;
      const double dist = std::max(u.norm(), 1e-12);
      for (int a = 0; a < 3; ++a) input(i, fg.cols + a) = static_cast<float>(u[a] / dist);
      input(i, fg.cols + 3) = static_cast<float>(dist);
    }
    opacity.Forward(input, &y, &hidden);
    weight += (y.array().tanh().max(0.0f) / float(viewpoints.size())).matrix();
  }
  for (int i = 0; i < n; ++i)
    if (weight.row(i).sum() <= 0) weight.row(i).setOnes();  // never drawn: all slots alike
  return weight;
}

}  // namespace

AnchorSegmentation DecodeAnchorSegmentation(const ParameterStore& store,
                                            const std::vector<Eigen::Vector3d>& viewpoints) {
  AnchorModel::ReadOptions(store);  // checks the tensors fit together
  const RowMatrix<float> weight = SlotWeights(store, viewpoints);
  const TensorView x = store.Get(AnchorModel::kPosition),
                   fs = store.Get(AnchorModel::kSegmentation);
  RowMatrix<float> input(x.rows, fs.cols + 3);
  for (int i = 0; i < x.rows; ++i) {
    for (int c = 0; c < fs.cols; ++c) input(i, c) = static_cast<float>(fs.at(i, c));
    for (int a = 0; a < 3; ++a) input(i, fs.cols + a) = static_cast<float>(x.at(i, a));
  }
  AnchorSegmentation out;
  RowMatrix<float>* targets[2] = {&out.instance, &out.hierarchical};
  const char* decoders[2] = {AnchorModel::kDecoderInstance, AnchorModel::kDecoderHierarchical};
  for (int d = 0; d < 2; ++d) {
    RowMatrix<float> y, hidden;
    Decoder(store, decoders[d]).Forward(input, &y, &hidden);
    *targets[d] = SlotMeanNormalised(y, weight);
  }
  return out;
}

SuperGSet MakeSuperGSet(const std::vector<int>& superg_of_anchor, int num_superg,
                        const RowMatrix<float>& positions, const AnchorSegmentation& f) {
  const int n = static_cast<int>(superg_of_anchor.size());
  if (positions.rows() != n || f.instance.rows() != n || f.hierarchical.rows() != n)
    throw Error("SuperGSet", "assignment and anchor features differ in size");
  SuperGSet s;
  s.num_superg = num_superg;
  s.superg_of_anchor = superg_of_anchor;
  s.centres = RowMatrix<float>::Zero(num_superg, 3);
  s.instance = RowMatrix<float>::Zero(num_superg, f.instance.cols());
  s.hierarchical = RowMatrix<float>::Zero(num_superg, f.hierarchical.cols());
  std::vector<int> count(num_superg, 0);
  for (int i = 0; i < n; ++i) {
    const int j = superg_of_anchor[i];
    if (j < 0 || j >= num_superg) throw Error("SuperGSet", "SuperG index out of range");
    s.centres.row(j) += positions.row(i);
    s.instance.row(j) += f.instance.row(i);
    s.hierarchical.row(j) += f.hierarchical.row(i);
    ++count[j];
  }
  for (int j = 0; j < num_superg; ++j) {
    if (count[j] == 0) throw Error("SuperGSet", "SuperG " + std::to_string(j) + " has no anchors");
    s.centres.row(j) /= float(count[j]);
    s.instance.row(j) /= std::max(s.instance.row(j).norm(), 1e-12f);
    s.hierarchical.row(j) /= std::max(s.hierarchical.row(j).norm(), 1e-12f);
  }
  s.instance_of_superg.assign(num_superg, 0);
  s.part_of_superg.assign(num_superg, 0);
  s.num_instances = s.num_parts = num_superg > 0 ? 1 : 0;
  s.association = AnchorAssociation::Hard(superg_of_anchor);
  return s;
}

void GroupSuperGs(SuperGSet* s, const GroupingOptions& o) {
  if (o.linkage != "single" && o.linkage != "mean")
    throw Error("query.grouping_linkage", "must be single or mean, got '" + o.linkage + "'");
  std::vector<int> all(static_cast<size_t>(s->num_superg));
  std::iota(all.begin(), all.end(), 0);
  std::vector<int> anchors(s->num_superg, 0);
  for (int j : s->superg_of_anchor) ++anchors[j];
  auto groups = [&](const std::vector<int>& members, const RowMatrix<float>& f, double tau) {
    if (o.linkage == "mean") return MeanLinkage(s->centres, members, o.graph_k, f, anchors, tau);
    return Components(s->centres, members, o.graph_k,
                      [&](int a, int b) { return f.row(a).dot(f.row(b)) > tau; });
  };
  s->instance_of_superg = groups(all, s->instance, o.tau_ins);
  s->num_instances = 0;
  for (int v : s->instance_of_superg) s->num_instances = std::max(s->num_instances, v + 1);
  std::vector<std::vector<int>> members(s->num_instances);
  for (int j = 0; j < s->num_superg; ++j) members[s->instance_of_superg[j]].push_back(j);
  s->num_parts = 0;
  for (const std::vector<int>& m : members) {
    const std::vector<int> parts = groups(m, s->hierarchical, o.tau_hier);
    int most = 0;
    for (size_t a = 0; a < m.size(); ++a) {
      s->part_of_superg[m[a]] = s->num_parts + parts[a];
      most = std::max(most, parts[a] + 1);
    }
    s->num_parts += most;
  }
}

std::vector<std::pair<int, int>> SuperGGraphEdges(const SuperGSet& s,
                                                  const std::vector<int>& members, int k) {
  std::vector<std::pair<int, int>> edges;
  for (const auto& [a, b] : KnnEdges(s.centres, members, k))
    edges.emplace_back(std::min(members[a], members[b]), std::max(members[a], members[b]));
  std::sort(edges.begin(), edges.end());
  return edges;
}

std::vector<std::vector<int>> SuperGSet::AnchorsOf() const {
  std::vector<std::vector<int>> out(num_superg);
  for (size_t i = 0; i < superg_of_anchor.size(); ++i)
    out[superg_of_anchor[i]].push_back(static_cast<int>(i));
  return out;
}

std::vector<int> SuperGSet::InstanceOfAnchor() const {
  std::vector<int> out(superg_of_anchor.size());
  for (size_t i = 0; i < out.size(); ++i) out[i] = instance_of_superg[superg_of_anchor[i]];
  return out;
}

std::vector<int> SuperGSet::PartOfAnchor() const {
  std::vector<int> out(superg_of_anchor.size());
  for (size_t i = 0; i < out.size(); ++i) out[i] = part_of_superg[superg_of_anchor[i]];
  return out;
}

void AddSuperGTensors(const SuperGSet& s, const AnchorSegmentation& f, ParameterStore* store) {
  auto column = [](const std::vector<int>& v) { return std::vector<double>(v.begin(), v.end()); };
  auto matrix = [](const RowMatrix<float>& m) {
    return std::vector<double>(m.data(), m.data() + m.size());
  };
  store->Add("superg.of_anchor", static_cast<int>(s.superg_of_anchor.size()), 1,
             column(s.superg_of_anchor));
  store->Add("superg.instance", s.num_superg, 1, column(s.instance_of_superg));
  store->Add("superg.part", s.num_superg, 1, column(s.part_of_superg));
  store->Add("superg.anchor_instance", static_cast<int>(f.instance.rows()),
             static_cast<int>(f.instance.cols()), matrix(f.instance));
  store->Add("superg.anchor_hierarchical", static_cast<int>(f.hierarchical.rows()),
             static_cast<int>(f.hierarchical.cols()), matrix(f.hierarchical));
  if (s.soft) {
    const AnchorAssociation& a = s.association;
    const int n = a.anchors();
    store->Add("superg.association", n, a.k, std::vector<double>(a.superg.begin(), a.superg.end()));
    store->Add("superg.association_weight", n, a.k,
               std::vector<double>(a.weight.begin(), a.weight.end()));
  }
}

SuperGSet ReadSuperGSet(const ParameterStore& stage2, const ParameterStore& stage1) {
  auto ints = [&](const char* name, int rows, int limit) {
    const TensorView t = stage2.Get(name);
    if (t.cols != 1 || (rows >= 0 && t.rows != rows))
      throw Error(name,
                  "has " + std::to_string(t.rows) + " x " + std::to_string(t.cols) + " values");
    std::vector<int> v(t.rows);
    for (int i = 0; i < t.rows; ++i) {
      if (!(t.data[i] >= 0 && t.data[i] < limit))
        throw Error(name, "value out of range at row " + std::to_string(i));
      v[i] = static_cast<int>(t.data[i]);
    }
    return v;
  };
  const int n = AnchorModel::Count(stage1);
  const int S = stage2.Get("superg.instance").rows;
  const std::vector<int> of_anchor = ints("superg.of_anchor", n, S);
  const TensorView x = stage1.Get(AnchorModel::kPosition);
  RowMatrix<float> positions(n, 3);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) positions(i, a) = static_cast<float>(x.at(i, a));
  AnchorSegmentation features;
  for (auto [name, target] : {std::pair{"superg.anchor_instance", &features.instance},
                              std::pair{"superg.anchor_hierarchical", &features.hierarchical}}) {
    const TensorView t = stage2.Get(name);
    if (t.rows != n)
      throw Error(name,
                  "has " + std::to_string(t.rows) + " rows for " + std::to_string(n) + " anchors");
    target->resize(t.rows, t.cols);
    for (int64_t e = 0; e < t.size(); ++e) target->data()[e] = static_cast<float>(t.data[e]);
  }
  SuperGSet s = MakeSuperGSet(of_anchor, S, positions, features);
  s.instance_of_superg = ints("superg.instance", S, S);
  s.part_of_superg = ints("superg.part", S, S);
  s.num_instances = s.num_parts = 0;
  for (int j = 0; j < S; ++j) {
    s.num_instances = std::max(s.num_instances, s.instance_of_superg[j] + 1);
    s.num_parts = std::max(s.num_parts, s.part_of_superg[j] + 1);
  }
  if (stage2.Has("superg.association")) {
    const TensorView ids = stage2.Get("superg.association");
    const TensorView weights = stage2.Get("superg.association_weight");
    if (ids.rows != n || weights.rows != n || weights.cols != ids.cols)
      throw Error("superg.association", "does not have one row of candidates per anchor");
    s.association = AnchorAssociation{static_cast<int>(ids.cols), {}, {}};
    for (int64_t e = 0; e < ids.size(); ++e) {
      if (!(ids.data[e] >= -1 && ids.data[e] < S))
        throw Error("superg.association", "SuperG id out of range at entry " + std::to_string(e));
      s.association.superg.push_back(static_cast<int32_t>(ids.data[e]));
    }
    s.association.weight.assign(weights.data, weights.data + weights.size());
    s.association.Check(n, S, "superg.association");
    if (s.association.Strongest() != of_anchor)
      throw Error("superg.association", "disagrees with superg.of_anchor");
    s.soft = true;
  }
  return s;
}

GroupingOptions GroupingOptions::FromConfig(const Config& config) {
  GroupingOptions o;
  o.graph_k = static_cast<int>(config.GetInt("query.graph_k"));
  o.tau_ins = config.GetDouble("query.tau_ins");
  o.tau_hier = config.GetDouble("query.tau_hier");
  o.linkage = config.GetString("query.grouping_linkage");
  return o;
}

}  // namespace sg
