#include "experiments/pipeline/run_report.h"

#include <algorithm>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/json_file.h"
#include "experiments/pipeline/document.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

nlohmann::json Metrics(const fs::path& file) {
  return fs::exists(file) ? ReadJsonFile(file) : nlohmann::json();
}

std::string Number(const nlohmann::json& j, const char* key, double scale, int decimals) {
  return j.contains(key) && j[key].is_number() ? Fixed(j[key].get<double>() * scale, decimals)
                                               : "–";
}

// The first `n` PNGs of a folder, by name.
std::vector<fs::path> Pngs(const fs::path& run, const fs::path& folder, size_t n,
                           const std::string& contains = "") {
  std::vector<fs::path> out;
  if (!fs::is_directory(run / folder)) return out;
  for (const fs::directory_entry& e : fs::directory_iterator(run / folder))
    if (e.path().extension() == ".png" &&
        e.path().filename().string().find(contains) != std::string::npos)
      out.push_back(folder / e.path().filename());
  std::sort(out.begin(), out.end());
  if (out.size() > n) out.resize(n);
  return out;
}

std::vector<std::pair<fs::path, std::string>> Captioned(const std::vector<fs::path>& paths) {
  std::vector<std::pair<fs::path, std::string>> out;
  for (const fs::path& p : paths) out.emplace_back(p, p.stem().string());
  return out;
}

}  // namespace

int WriteRunReport(const fs::path& run, const RunReportOptions& options) {
  if (!fs::is_directory(run / "checkpoints") && !fs::is_directory(run / "stage1"))
    throw Error(run, "not a run folder (no checkpoints/ or stage1/)");
  const nlohmann::json s1 = Metrics(run / "stage1" / "metrics.json"),
                       s2 = Metrics(run / "stage2" / "metrics.json"),
                       s3 = Metrics(run / "stage3" / "metrics.json"),
                       lerf = Metrics(run / "eval" / "lerf-ovs" / "metrics.json"),
                       semantic = Metrics(run / "eval" / "semantic" / "metrics.json"),
                       scannet = Metrics(run / "eval" / "scannet" / "metrics.json"),
                       scannet3d = Metrics(run / "eval" / "scannet-3d" / "metrics.json");
  const size_t n = static_cast<size_t>(std::max(options.views, 1));
  const std::string name = options.name.empty()
                               ? fs::absolute(run).lexically_normal().filename().string()
                               : options.name;
  Document doc("Run report: " + name);
  doc.Text(
      "Everything below is read from the run folder (each stage's `metrics.json` and previews, "
      "and the evaluations); the Markdown version is `report.md`.");

  std::vector<Document::Row> headline;
  if (!s1.is_null())
    headline.push_back(
        {"1: neural Gaussians + feature fields",
         Number(s1, "anchors", 1, 0) + " anchors, test PSNR " + Number(s1, "mean_psnr", 1, 2) +
             " dB, instance ARI " + Number(s1, "mean_instance_ari", 1, 3) + ", part ARI " +
             Number(s1, "mean_part_ari", 1, 3) + ", " + Number(s1, "train_seconds", 1, 0) + " s"});
  if (!s2.is_null())
    headline.push_back({"2: SuperGs (" + s2.value("clustering", std::string("?")) + ")",
                        Number(s2, "superg", 1, 0) + " SuperGs, " + Number(s2, "instances", 1, 0) +
                            " instances, " + Number(s2, "parts", 1, 0) + " parts; purity " +
                            Number(s2, "purity", 1, 4) + ", instance ARI " +
                            Number(s2, "instance_ari", 1, 3) + ", " + Number(s2, "seconds", 1, 0) +
                            " s"});
  if (!s3.is_null())
    headline.push_back({"3: language field (" + s3.value("method", std::string("?")) + ")",
                        "mean 1 - cos " + Number(s3, "loss", 1, 4) + " over " +
                            Number(s3, "views", 1, 0) + " views, " + Number(s3, "seconds", 1, 1) +
                            " s"});
  if (!lerf.is_null())
    headline.push_back({"3D selection (LERF-OVS)",
                        "mIoU " + Number(lerf, "miou", 100, 2) + ", mAcc@0.25 " +
                            Number(lerf, "macc", 100, 2) + ", " +
                            Number(lerf, "seconds_per_query", 1000, 1) + " ms per query"});
  if (!semantic.is_null())
    headline.push_back({"2D semantic segmentation", "mIoU " + Number(semantic, "miou", 100, 2) +
                                                        ", mAcc " +
                                                        Number(semantic, "macc", 100, 2)});
  if (!scannet.is_null())
    headline.push_back(
        {"ScanNet 2D (20 classes)",
         "mIoU " + Number(scannet, "miou", 100, 2) + ", mAcc " + Number(scannet, "macc", 100, 2)});
  if (scannet3d.contains("subsets"))
    for (const nlohmann::json& subset : scannet3d["subsets"])
      headline.push_back(
          {"ScanNet 3D (" + subset.value("name", std::string("?")) + ")",
           "mIoU " + Number(subset, "miou", 100, 2) + ", mAcc " + Number(subset, "macc", 100, 2)});
  if (lerf.contains("amodal"))
    for (const nlohmann::json& a : lerf["amodal"])
      headline.push_back({"partly hidden " + a.value("category", std::string("object")),
                          "amodal IoU " + Number(a, "amodal_iou", 100, 2) + ", visible-only " +
                              Number(a, "visible_only_iou", 100, 2)});
  doc.Heading("Results").Table({"stage", "result"}, headline);

  struct Section {
    const char* title;
    const char* text;
    fs::path folder;
    std::string contains;
  };
  const std::vector<Section> sections = {
      {"Stage 1: renders and feature fields",
       "Each row: render, image, instance features, hierarchical features "
       "(PCA colours).",
       "stage1/previews", ""},
      {"Stage 2: SuperGs, instances and parts",
       "Each row: image, SuperGs, instances, parts (distinct colours).", "stage2/previews", ""},
      {"Stage 3: language field",
       "Image and the SuperG language features (first three principal components).",
       "stage3/previews", ""},
  };
  int shown = 0;
  for (const Section& s : sections) {
    const std::vector<fs::path> images = Pngs(run, s.folder, n, s.contains);
    if (images.empty()) continue;
    doc.Heading(s.title).Text(s.text).Images(Captioned(images));
    shown += static_cast<int>(images.size());
  }
  // Query overlays: every query at the first test view that has them.
  const std::vector<fs::path> first = Pngs(run, "eval/lerf-ovs/overlays", 1);
  if (!first.empty()) {
    const std::string stem = first[0].stem().string();
    const std::string frame = stem.substr(0, stem.find('_', stem.find('_') + 1));  // frame_00004
    const std::vector<fs::path> overlays = Pngs(run, "eval/lerf-ovs/overlays", 64, frame + "_");
    doc.Heading("Text queries (3D selection)")
        .Text("At " + frame + ": green the ground truth, red the selection rendered alone.")
        .Images(Captioned(overlays));
    shown += static_cast<int>(overlays.size());
  }
  for (const auto& [j, title, score] :
       {std::tuple{&lerf, "Per query (3D selection)", "mAcc@0.25"},
        std::tuple{&semantic, "Per class (semantic segmentation)", "recall"},
        std::tuple{&scannet, "Per class (ScanNet 2D)", "recall"}}) {
    if (j->is_null() || !j->contains("classes")) continue;
    std::vector<Document::Row> rows;
    for (const nlohmann::json& c : (*j)["classes"])
      rows.push_back({c.value("name", std::string()), Number(c, "frames", 1, 0),
                      Number(c, "iou", 100, 2), Number(c, "accuracy", 100, 2)});
    doc.Heading(title).Table({"name", "frames", "IoU", score}, rows);
  }
  const std::vector<fs::path> semantic_maps = Pngs(run, "eval/semantic/overlays", n);
  if (!semantic_maps.empty()) {
    doc.Text("Semantic maps at test views:").Images(Captioned(semantic_maps));
    shown += static_cast<int>(semantic_maps.size());
  }
  WriteFileAtomic(run / "report.md", doc.ToMarkdown());
  WriteFileAtomic(run / "report.html", doc.ToHtml(run));
  return shown;
}

}  // namespace sg
