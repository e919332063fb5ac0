#include "experiments/pipeline/evaluate.h"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/json_file.h"
#include "core/io/npy.h"
#include "core/io/scannet.h"
#include "core/model/anchor_model.h"
#include "core/progress.h"
#include "core/raster_camera.h"
#include "core/visualize.h"
#include "experiments/pipeline/document.h"
#include "experiments/pipeline/run_folder.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

cv::Mat AtSize(const cv::Mat& mask, int height, int width) {
  if (mask.rows == height && mask.cols == width) return mask;
  cv::Mat out;
  cv::resize(mask, out, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  return out;
}

std::string FileName(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return s;
}

// One object's mask of a synthetic-scene ground-truth stack (objects x H x W, uint8), at the
// render's size (the stack is at the images' full size; a run may render them downscaled).
cv::Mat ObjectMask(const fs::path& path, int object, int height, int width) {
  const NpyArray a = ReadNpy(path);
  if (a.shape.size() != 3 || object >= a.shape[0] ||
      a.bytes.size() != size_t(a.shape[0]) * a.shape[1] * a.shape[2])
    throw Error(path, "expected (objects, H, W) uint8 masks with object " + std::to_string(object));
  const int H = static_cast<int>(a.shape[1]), W = static_cast<int>(a.shape[2]);
  const size_t plane = static_cast<size_t>(H) * W;
  cv::Mat m(H, W, CV_8U);
  std::memcpy(m.data, a.bytes.data() + object * plane, plane);
  return AtSize(m != 0, height, width);
}

// The per-query (LERF-OVS) or per-class (the others) table with the means, in percent.
void AddResultsTable(const std::string& protocol, const std::vector<ClassScore>& classes,
                     double miou, double macc, int pairs, Document* doc) {
  const bool lerf = protocol == "lerf-ovs";
  std::vector<Document::Row> rows;
  for (const ClassScore& c : classes)
    rows.push_back(
        {c.name, std::to_string(c.frames), Fixed(100 * c.iou, 2), Fixed(100 * c.accuracy, 2)});
  rows.push_back({lerf ? "**mean over " + std::to_string(pairs) + " pairs**"
                       : "**mean over " + std::to_string(classes.size()) + " classes**",
                  "", "**" + Fixed(100 * miou, 2) + "**", "**" + Fixed(100 * macc, 2) + "**"});
  doc->Table(lerf ? Document::Row{"query", "frames", "mIoU", "mAcc"}
                  : Document::Row{"class", protocol == "scannet-3d" ? "vertices" : "views", "IoU",
                                  "recall"},
             rows);
}

void EvaluateLerfOvs(const Dataset& d, const LanguageScene& scene, const Config& config,
                     const TextFeatures& texts, const fs::path& out, EvalResult* r) {
  const QueryOptions options = QueryOptions::FromConfig(config);
  const double threshold = options.alpha_threshold,
               acc = config.GetDouble("eval.acc_iou_threshold");
  const RowMatrix<float> negatives = RelevanceNegatives(texts, config);
  const float temperature = options.relevance_temperature;
  const SelectionOptions& selection_options = options.selection;
  // The partly hidden object, when the scene describes one with amodal ground truth.
  std::string hidden_category;
  int hidden_object = -1;
  if (fs::exists(d.root / "scene.json")) {
    const nlohmann::json s = ReadJsonFile(d.root / "scene.json");
    hidden_object = s.value("partly_hidden_object", -1);
    if (hidden_object >= 0 && s.contains("objects") &&
        hidden_object < static_cast<int>(s["objects"].size()))
      hidden_category = s["objects"][hidden_object].value("category", "");
  }
  std::map<std::string, ClassScore> per_query;
  AmodalScore amodal;
  amodal.category = hidden_category;
  double query_seconds = 0;
  int done = 0, total = 0;
  for (int v : d.test) total += d.labels.count(d.views[v].name);
  if (total == 0)
    throw Error(d.root / "label", "no LERF label JSON for any test view: nothing to evaluate");
  Progress progress("eval lerf-ovs");
  for (int v : d.test) {
    const View& view = d.views[v];
    const auto label = d.labels.find(view.name);
    if (label == d.labels.end()) continue;
    const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    const int H = camera.height, W = camera.width;
    std::vector<cv::Mat> overlays;
    for (const auto& [category, gt_mask] : label->second.CategoryMasks()) {
      const auto start = Clock::now();
      const int row = texts.Require(category, "LERF label of " + view.name);
      const Eigen::VectorXf query = texts.embeddings.row(row).transpose().cast<float>();
      const TextSelection selection = SelectByRelevance(
          scene, Relevance(scene.language, query, negatives, temperature), selection_options);
      const bool hidden = category == hidden_category;
      const cv::Mat mask =
          SelectionMask(scene.run.stage1, selection.keep_anchor, camera, threshold);
      query_seconds += Since(start);
      const cv::Mat gt = AtSize(gt_mask, H, W);
      const double iou = MaskIoU(mask, gt);
      ClassScore& c = per_query[category];
      c.name = category;
      c.iou += iou;
      c.accuracy += iou > acc;
      ++c.frames;
      r->miou += iou;
      r->macc += iou > acc;
      ++r->pairs;
      if (hidden && fs::exists(d.root / "gt" / (view.name + "_amodal.npy"))) {
        const cv::Mat full =
            ObjectMask(d.root / "gt" / (view.name + "_amodal.npy"), hidden_object, H, W);
        const cv::Mat seen =
            ObjectMask(d.root / "gt" / (view.name + "_visible.npy"), hidden_object, H, W);
        const cv::Mat visible =
            VisibleSelectionMask(scene.run.stage1, selection.keep_anchor, camera, threshold);
        amodal.amodal_iou += MaskIoU(mask, full);
        amodal.visible_only_iou += MaskIoU(visible, full);
        amodal.visible_iou += MaskIoU(visible, seen);
        amodal.protocol_iou += iou;
        ++amodal.frames;
      }
      cv::Mat panel = OverlayMask(OverlayMask(view.rgb * 0.7, gt, {0.1f, 0.9f, 0.1f}, 0.35f), mask,
                                  {0.9f, 0.1f, 0.1f}, 0.45f);
      overlays.push_back(panel);
      const std::string name = FileName(view.name) + "_" + FileName(category) + ".png";
      WritePng(out / "overlays" / name, panel);
      WritePng(out / "masks" / name, mask * 255);  // the scored mask, 0/255, for other tools
    }
    progress.Update(++done, total);
  }
  for (auto& [name, c] : per_query) {
    c.iou /= c.frames;
    c.accuracy /= c.frames;
    r->classes.push_back(c);
  }
  r->miou /= r->pairs;
  r->macc /= r->pairs;
  r->seconds_per_query = query_seconds / r->pairs;
  if (amodal.frames > 0) {
    for (double* x :
         {&amodal.amodal_iou, &amodal.visible_only_iou, &amodal.visible_iou, &amodal.protocol_iou})
      *x /= amodal.frames;
    r->amodal.push_back(amodal);
  }
}

// The semantic protocol, or scannet (the same on a ScanNet scene's label-filt).
void EvaluateSemantic(const Dataset& d, const LanguageScene& scene, const TextFeatures& texts,
                      const fs::path& out, EvalResult* r) {
  const bool scannet = r->protocol == "scannet";
  if (scannet && !d.scannet)
    throw Error("--protocol",
                "scannet needs a ScanNet scene (color/, pose/, intrinsic/, "
                "label-filt/); use semantic for semantic/ label images");
  if (!d.class_map)
    throw Error(scannet ? d.root / "label-filt" : d.root / "semantic" / "classes.json",
                scannet ? "missing: the scannet protocol needs ScanNet's label-filt images "
                          "(<scene>_2d-label-filt.zip)"
                        : "missing: the semantic protocol needs label images");
  const std::vector<std::string>& names = d.class_map->classes;
  const std::string where =
      scannet ? "text features (the 20 ScanNet classes)" : "semantic class map";
  RowMatrix<float> classes(names.size(), texts.embeddings.cols());
  for (size_t c = 0; c < names.size(); ++c)
    classes.row(c) =
        texts.embeddings
            .row(scannet ? ScanNetTextRow(texts, names[c], where) : texts.Require(names[c], where))
            .cast<float>();
  const int C = static_cast<int>(names.size());
  ClassTally tally(C);
  std::vector<int> views_present(C, 0);
  double seconds = 0;
  int done = 0;
  Progress progress("eval " + r->protocol);
  for (int v : d.test) {
    const View& view = d.views[v];
    const raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    const auto start = Clock::now();
    const cv::Mat labels = SemanticMap(scene, camera, classes);
    seconds += Since(start);
    const cv::Mat gt = AtSize(d.SemanticFor(v), camera.height, camera.width);
    std::vector<uint8_t> present(C, 0);
    for (int k = 0; k < camera.height * camera.width; ++k) {
      const int g = gt.ptr<int>()[k];
      if (g >= 0 && g < C) present[g] = 1;
      tally.Add(g, labels.ptr<int>()[k]);
    }
    for (int c = 0; c < C; ++c) views_present[c] += present[c];
    cv::Mat shown_gt = gt.clone(), shown = labels.clone();
    shown_gt.setTo(-1, gt >= C);
    WritePng(out / "overlays" / (FileName(view.name) + ".png"),
             TileImages({view.rgb, ColorizeIds(shown_gt), ColorizeIds(shown)}, 3));
    // The scored prediction for other tools: class index per pixel, the ignore label (255, or
    // 65535 past 255 classes) where no Gaussian is drawn.
    cv::Mat prediction = labels.clone();
    prediction.setTo(C > 255 ? 65535 : 255, labels < 0);
    WritePng(out / "masks" / (FileName(view.name) + ".png"), prediction);
    ++r->pairs;
    progress.Update(++done, static_cast<int>(d.test.size()));
  }
  if (r->pairs == 0) throw Error(d.root, "no test views to evaluate");
  r->classes = tally.Scores(names, views_present);
  MeanScores(r->classes, &r->miou, &r->macc);
  r->seconds_per_query = seconds / r->pairs;
  if (scannet) {
    r->unmapped_label_pixels = d.scannet->unmapped->pixels;
    r->unmapped_label_ids.assign(d.scannet->unmapped->ids.begin(), d.scannet->unmapped->ids.end());
  }
}

// OpenGaussian's point protocol on the mesh vertices (vertex_labels.h).
void EvaluateScanNet3d(const Dataset& d, const LanguageScene& scene, const TextFeatures& texts,
                       const fs::path& out, EvalResult* r) {
  if (!d.scannet)
    throw Error("--protocol",
                "scannet-3d needs a ScanNet scene (color/, pose/, intrinsic/ and "
                "<scene>_vh_clean_2.labels.ply)");
  if (d.scannet->mesh_labels.empty())
    throw Error(d.root / (d.root.filename().string() + "_vh_clean_2.labels.ply"),
                "missing: the scannet-3d protocol needs the mesh's vertex labels");
  const ScanNetMesh mesh = ReadScanNetMesh(d.scannet->mesh_labels);
  if (mesh.labels.empty())
    throw Error(d.scannet->mesh_labels, "vertex property 'label' is missing");
  const auto start = Clock::now();
  const std::vector<int> gaussian =
      NearestPoints(mesh.points, NeuralGaussianPositions(scene.run.stage1));
  const int k = AnchorModel::ReadOptions(scene.run.stage1).num_offsets;
  if (scene.run.superg.superg_of_anchor.size() !=
      static_cast<size_t>(AnchorModel::Count(scene.run.stage1)))
    throw Error("scannet-3d", "the SuperG assignment does not cover the stage-1 anchors");
  std::vector<int> superg(gaussian.size());
  for (size_t v = 0; v < gaussian.size(); ++v)
    superg[v] = scene.run.superg.superg_of_anchor[static_cast<size_t>(gaussian[v] / k)];
  const double nearest_seconds = Since(start);
  double seconds = 0;
  std::vector<int> shown;  // the 19 classes' prediction per vertex, as NYU40 ids
  for (const ClassSubset& subset : OpenGaussianSubsets()) {
    const std::vector<std::string> names = subset.Names();
    const auto t = Clock::now();
    RowMatrix<float> classes(names.size(), texts.embeddings.cols());
    for (size_t c = 0; c < names.size(); ++c)
      classes.row(c) =
          texts.embeddings
              .row(ScanNetTextRow(texts, names[c], "text features (ScanNet, " + subset.name + ")"))
              .cast<float>();
    const std::vector<int> superg_class = BestClass(scene.language, classes);
    std::vector<int> predicted(superg.size());
    for (size_t v = 0; v < superg.size(); ++v) predicted[v] = superg_class[superg[v]];
    seconds += Since(t);
    r->subsets.push_back(ScoreVertices(mesh.labels, predicted, subset));
    if (shown.empty())
      for (int c : predicted) shown.push_back(subset.nyu40[c]);
  }
  r->miou = r->subsets[0].miou;
  r->macc = r->subsets[0].macc;
  r->classes = r->subsets[0].classes;
  r->pairs = static_cast<int>(mesh.points.size());
  r->seconds_per_query = nearest_seconds + seconds / static_cast<double>(r->subsets.size());
  // The 19 classes' prediction as a labelled mesh (NYU40 ids, coloured by them) for viewers.
  ScanNetMesh predicted_mesh;
  predicted_mesh.points = mesh.points;
  predicted_mesh.labels = shown;
  for (int id : shown) {
    const cv::Vec3f c = IdColor(id);
    predicted_mesh.colors.emplace_back(c[0], c[1], c[2]);
  }
  WriteScanNetMesh(out / "vertex_classes.ply", predicted_mesh);
}

}  // namespace

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size()) throw Error("MaskIoU", "masks of different sizes");
  const cv::Mat in_a = a != 0, in_b = b != 0;  // any non-zero value is in, whatever its bits
  const double inter = cv::countNonZero(in_a & in_b), uni = cv::countNonZero(in_a | in_b);
  return uni > 0 ? inter / uni : 0.0;
}

EvalResult Evaluate(const Dataset& d, const LanguageScene& scene, const Config& config,
                    const std::string& protocol, const TextFeatures& texts,
                    const fs::path& out_dir) {
  if (d.test.empty()) throw Error(d.root, "has no test views: nothing to evaluate");
  EvalResult r;
  r.protocol = protocol;
  StageFolder out(out_dir);
  if (protocol == "lerf-ovs")
    EvaluateLerfOvs(d, scene, config, texts, out.path(), &r);
  else if (protocol == "semantic" || protocol == "scannet")
    EvaluateSemantic(d, scene, texts, out.path(), &r);
  else if (protocol == "scannet-3d")
    EvaluateScanNet3d(d, scene, texts, out.path(), &r);
  else
    throw Error("--protocol", "unknown protocol '" + protocol +
                                  "' (valid: lerf-ovs, semantic, scannet, scannet-3d)");
  r.scene_state_mb = scene.bytes() / 1e6;
  r.peak_rss_mb = PeakResidentMb();

  nlohmann::json j{{"protocol", r.protocol},
                   {"split", d.split},
                   {"miou", r.miou},
                   {"macc", r.macc},
                   {"pairs", r.pairs},
                   {"seconds_per_query", r.seconds_per_query},
                   {"scene_state_mb", r.scene_state_mb},
                   {"peak_rss_mb", r.peak_rss_mb},
                   {"classes", nlohmann::json::array()}};
  for (const ClassScore& c : r.classes)
    j["classes"].push_back(
        {{"name", c.name}, {"iou", c.iou}, {"accuracy", c.accuracy}, {"frames", c.frames}});
  for (const SubsetScore& s : r.subsets) {
    nlohmann::json subset{{"name", s.name},
                          {"miou", s.miou},
                          {"macc", s.macc},
                          {"vertices", s.vertices},
                          {"classes", nlohmann::json::array()}};
    for (const ClassScore& c : s.classes)
      subset["classes"].push_back(
          {{"name", c.name}, {"iou", c.iou}, {"accuracy", c.accuracy}, {"vertices", c.frames}});
    j["subsets"].push_back(subset);
  }
  if (protocol == "scannet") {
    j["unmapped_label_pixels"] = r.unmapped_label_pixels;
    j["unmapped_label_ids"] = r.unmapped_label_ids;
  }
  for (const AmodalScore& a : r.amodal)
    j["amodal"].push_back({{"category", a.category},
                           {"frames", a.frames},
                           {"amodal_iou", a.amodal_iou},
                           {"visible_only_iou", a.visible_only_iou},
                           {"visible_iou", a.visible_iou},
                           {"protocol_iou", a.protocol_iou}});
  const View& first = d.views[d.test[0]];
  Document doc("Evaluation: " + protocol);
  doc.Text("Views: " + std::to_string(d.test.size()) + " evaluated, " +
           std::to_string(d.train.size()) + " trained; split: " + d.split + ".");
  if (r.subsets.empty()) {
    AddResultsTable(protocol, r.classes, r.miou, r.macc, r.pairs, &doc);
  } else {
    doc.Text("Mesh vertices: " + std::to_string(r.pairs) +
             ", each with the class of its nearest neural Gaussian's SuperG; per subset of "
             "OpenGaussian's, the argmax over its classes only, vertices of other classes "
             "ignored.");
    for (const SubsetScore& s : r.subsets) {
      doc.Heading(s.name + " (" + std::to_string(s.vertices) + " vertices)");
      AddResultsTable(protocol, s.classes, s.miou, s.macc, s.vertices, &doc);
    }
  }
  if (protocol == "scannet")
    doc.Text("Label pixels whose raw id the label tsv lacks (ignored): " +
             std::to_string(r.unmapped_label_pixels) + ".");
  const std::string per_query = protocol == "scannet-3d"
                                    ? "all vertices' classes, one subset"
                                    : std::string(protocol == "lerf-ovs" ? "mask" : "label map") +
                                          ", one " + std::to_string(first.camera.width) + "x" +
                                          std::to_string(first.camera.height) + " view";
  doc.Text("Time per query (text to " + per_query + "): " + Fixed(1000 * r.seconds_per_query, 1) +
           " ms. Query-time scene state " + Fixed(r.scene_state_mb, 1) +
           " MB; peak resident memory " + Fixed(r.peak_rss_mb, 1) + " MB.");
  for (const AmodalScore& a : r.amodal)
    doc.Text("Partly hidden object `" + a.category + "` over " + std::to_string(a.frames) +
             " frames (IoU x 100): selection alone vs amodal ground truth " +
             Fixed(100 * a.amodal_iou, 2) +
             "; visible pixels of the selection vs amodal ground "
             "truth " +
             Fixed(100 * a.visible_only_iou, 2) + "; visible vs visible " +
             Fixed(100 * a.visible_iou, 2) + "; protocol mask vs visible ground truth " +
             Fixed(100 * a.protocol_iou, 2) + ".");
  if (protocol == "scannet-3d")
    doc.Text(
        "`vertex_classes.ply`: the mesh vertices with the 19 classes' prediction (NYU40 id in "
        "`label`, coloured by it).");
  else
    doc.Text("`overlays/`: " +
             std::string(protocol == "lerf-ovs"
                             ? "per frame and query, green: ground truth, red: selection"
                             : "per view, image, ground-truth classes, predicted classes") +
             ".");
  out.Commit(j, doc, "results.md", config);
  return r;
}

}  // namespace sg
