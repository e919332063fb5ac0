#include "experiments/pipeline/viewer_data.h"

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <numeric>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/npy.h"
#include "core/io/ply.h"
#include "core/model/anchor_association.h"
#include "core/model/stage1_renderer.h"
#include "core/model/superg_graph.h"
#include "core/model/superg_weights.h"
#include "core/raster_camera.h"
#include "experiments/pipeline/document.h"
#include "experiments/pipeline/query.h"
#include "experiments/pipeline/stage3.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

// Bumped whenever a file's layout changes; the page refuses other versions.
constexpr int kFormatVersion = 1;

uint32_t Fnv1a(const std::string& bytes) {
  uint32_t h = 2166136261u;
  for (const unsigned char c : bytes) h = (h ^ c) * 16777619u;
  return h;
}

std::string Hex(uint32_t v) {
  static const char* digits = "0123456789abcdef";
  std::string s(8, '0');
  for (int i = 7; i >= 0; --i, v >>= 4) s[i] = digits[v & 15];
  return s;
}

template <typename T>
std::string Bytes(const std::vector<T>& v) {
  std::string s(v.size() * sizeof(T), '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

std::string Float16(const float* data, size_t count) {
  std::vector<uint16_t> h(count);
  for (size_t i = 0; i < count; ++i) h[i] = FloatToHalf(data[i]);
  return Bytes(h);
}

// The named arrays of data/, with their types for the manifest.
struct Payloads {
  struct Entry {
    std::string name, dtype;
    std::vector<int64_t> shape;
    std::string bytes;
  };
  std::vector<Entry> entries;
  void Add(std::string name, std::string dtype, std::vector<int64_t> shape, std::string bytes) {
    entries.push_back({std::move(name), std::move(dtype), std::move(shape), std::move(bytes)});
  }
};

// Per pixel, the SuperG of largest summed blend weight (the lowest id among equals), -1 where
// nothing is drawn: `supergseg click`'s rule, with the hard assignment it uses.
std::vector<int32_t> PickBuffer(const SuperGRun& run, const raster::RasterCamera& camera) {
  const SuperGSet& g = run.superg;
  const SuperGWeights w = RenderSuperGWeights(
      run.stage1, AnchorAssociation::Hard(g.superg_of_anchor), g.num_superg, camera);
  std::vector<int32_t> pick(size_t(camera.width) * camera.height, -1);
  for (int r = 0; r < w.rows(); ++r) pick[w.pixels[r]] = w.Strongest(r);
  return pick;
}

}  // namespace

ViewerData WriteViewerData(const Dataset& d, const Config& config, const fs::path& run,
                           const fs::path& dir) {
  if (d.train.empty()) throw Error(d.root, "has no training view to decode the Gaussians at");
  ViewerData out;
  // Queries need stage 3 and the text features; without either the page still shows the scene.
  LanguageScene scene;
  const TextFeatures* texts = nullptr;
  if (!fs::exists(Stage3CheckpointPath(run))) {
    out.queries_disabled = "the run has no stage-3 checkpoint (" +
                           Stage3CheckpointPath(run).string() +
                           "): run `supergseg train --stage 3` for text queries";
    LoadSuperGRun(run, &scene.run);
  } else if (!d.text_features) {
    out.queries_disabled = "the scene has no text_features.json (" +
                           (d.root / "text_features.json").string() + "), the query vocabulary";
    LoadSuperGRun(run, &scene.run);
  } else {
    LoadLanguageScene(run, &scene);
    texts = &*d.text_features;
    out.queries = true;
  }
  const SuperGSet& g = scene.run.superg;
  const GroupingOptions grouping = GroupingOptions::FromConfig(config);
  const QueryOptions query = QueryOptions::FromConfig(config);
  Payloads p;

  // The scene, decoded at the first training view as --export decodes it.
  const View& reference = d.views[d.train.front()];
  const GaussianCloud cloud = NeuralGaussianCloud(
      scene.run.stage1, ToRasterCamera(reference.camera, reference.pose), {},
      {"superg", "instance", "part"}, {g.superg_of_anchor, g.InstanceOfAnchor(), g.PartOfAnchor()});
  WriteGaussianPly(dir / "scene.ply", cloud);
  out.gaussians = static_cast<int>(cloud.size());
  p.Add("scene.ply", "ply", {out.gaussians}, ReadFileBytes(dir / "scene.ply"));

  // Per SuperG.
  const int s = g.num_superg;
  std::vector<int32_t> anchors(s, 0);
  for (int j : g.superg_of_anchor) ++anchors[j];
  p.Add("superg_instance", "int32", {s},
        Bytes(std::vector<int32_t>(g.instance_of_superg.begin(), g.instance_of_superg.end())));
  p.Add("superg_part", "int32", {s},
        Bytes(std::vector<int32_t>(g.part_of_superg.begin(), g.part_of_superg.end())));
  p.Add("superg_anchors", "int32", {s}, Bytes(anchors));
  p.Add("superg_hierarchical", "float32", {s, g.hierarchical.cols()},
        std::string(reinterpret_cast<const char*>(g.hierarchical.data()),
                    g.hierarchical.size() * sizeof(float)));
  // The parts' graph: within each instance, its members' kNN edges (what GroupSuperGs groups).
  std::vector<std::vector<int>> members(g.num_instances);
  for (int j = 0; j < s; ++j) members[g.instance_of_superg[j]].push_back(j);
  std::vector<int32_t> edges;
  for (const std::vector<int>& m : members)
    for (const auto& [a, b] : SuperGGraphEdges(g, m, grouping.graph_k))
      edges.push_back(a), edges.push_back(b);
  p.Add("part_edges", "int32", {static_cast<int64_t>(edges.size() / 2), 2}, Bytes(edges));

  nlohmann::json vocabulary = nlohmann::json::array(), negatives = nlohmann::json::array();
  if (out.queries) {
    p.Add("superg_language", "float16", {s, scene.language.cols()},
          Float16(scene.language.data(), scene.language.size()));
    p.Add("superg_support", "float32", {s}, Bytes(scene.support));
    const RowMatrix<float> e = texts->embeddings.cast<float>();
    p.Add("vocabulary", "float16", {e.rows(), e.cols()}, Float16(e.data(), e.size()));
    for (const std::string& name : texts->names) vocabulary.push_back(name);
    // The rows RelevanceNegatives finds (it prints which are missing).
    RelevanceNegatives(*texts, config);
    for (const std::string& name : config.GetStringList("query.relevance_negatives"))
      if (const int r = texts->Find(name); r >= 0) negatives.push_back(r);
    out.vocabulary = static_cast<int>(e.rows());
  }

  // The test views: cameras and the SuperG a click picks at each pixel.
  nlohmann::json views = nlohmann::json::array();
  for (const int v : d.EvaluationViews()) {
    const View& view = d.views[v];
    const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    const std::string name = "pick_" + std::to_string(out.views++);
    p.Add(name, "int32", {camera.height, camera.width}, Bytes(PickBuffer(scene.run, camera)));
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> r = view.pose.R;
    views.push_back({{"name", view.name},
                     {"index", v},
                     {"width", view.camera.width},
                     {"height", view.camera.height},
                     {"fx", view.camera.fx},
                     {"fy", view.camera.fy},
                     {"cx", view.camera.cx},
                     {"cy", view.camera.cy},
                     {"R", std::vector<double>(r.data(), r.data() + 9)},
                     {"t", {view.pose.t.x(), view.pose.t.y(), view.pose.t.z()}},
                     {"pick", name}});
  }

  // The run id ties the data files to this manifest: a file from another run is reported.
  std::string sums;
  for (const auto& e : p.entries) sums += Hex(Fnv1a(e.bytes));
  const std::string run_id = Hex(Fnv1a(sums));
  nlohmann::json files = nlohmann::json::object();
  fs::create_directories(dir / "data");
  for (const auto& e : p.entries) {
    const nlohmann::json header{{"name", e.name}, {"run", run_id}};
    const std::string js = "SG.file(" + header.dump() + ",\"" + Base64(e.bytes) + "\");\n";
    WriteFileAtomic(dir / "data" / (e.name + ".js"), js);
    out.bytes += js.size();
    files[e.name] = {{"dtype", e.dtype},
                     {"shape", e.shape},
                     {"bytes", e.bytes.size()},
                     {"fnv1a", Hex(Fnv1a(e.bytes))}};
  }
  out.superg = s;
  out.instances = g.num_instances;
  out.parts = g.num_parts;
  const nlohmann::json manifest{
      {"format", "supergseg-viewer"},
      {"version", kFormatVersion},
      {"run", run_id},
      {"run_folder", fs::absolute(run).lexically_normal().string()},
      {"files", files},
      {"gaussians", out.gaussians},
      {"superg", s},
      {"instances", g.num_instances},
      {"parts", g.num_parts},
      {"decoded_at", reference.name},
      {"background", {d.background.x(), d.background.y(), d.background.z()}},
      {"queries", out.queries},
      {"queries_disabled", out.queries_disabled},
      {"query",
       {{"relevance_negatives", negatives},
        {"relevance_temperature", query.relevance_temperature},
        {"selection", query.selection.mode},
        {"selection_prior_support", query.selection.prior_support},
        {"alpha_threshold", query.alpha_threshold}}},
      {"grouping",
       {{"linkage", grouping.linkage},
        {"graph_k", grouping.graph_k},
        {"tau_ins", grouping.tau_ins},
        {"tau_hier", grouping.tau_hier}}},
      {"vocabulary", vocabulary},
      {"views", views}};
  const std::string js = "SG.manifest(" + manifest.dump() + ");\n";
  WriteFileAtomic(dir / "data" / "viewer.js", js);
  out.bytes += js.size();
  return out;
}

}  // namespace sg
