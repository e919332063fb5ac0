// `supergseg query --run RUN --text "..." [--text-features FILE] [--out DIR] [--export DIR]` and
// `supergseg eval --run RUN --protocol lerf-ovs|semantic|scannet|scannet-3d [--text-features
// FILE]`.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/folder_lock.h"
#include "core/io/image.h"
#include "core/raster_camera.h"
#include "core/visualize.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/pipeline/evaluate.h"
#include "experiments/pipeline/query.h"
#include "experiments/pipeline/selection_export.h"

namespace fs = std::filesystem;

namespace sg::cli {
namespace {

std::string Slug(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

}  // namespace

int RunQuery(const Invocation& invocation) {
  if (FLAGS_run.empty()) throw Error("--run", "required: a run folder with stages 1 to 3");
  if (FLAGS_text.empty()) throw Error("--text", "required: the text query");
  const fs::path run = FLAGS_run;
  const RunScene rs = LoadRunScene(run, invocation);
  LanguageScene scene;
  LoadLanguageScene(run, &scene);
  RegroupFromFlags(rs.config, &scene.run.superg);
  const TextFeatures texts = QueryTextFeatures(rs.dataset, FLAGS_text_features);
  const int row = texts.Require(FLAGS_text, "--text");
  const Eigen::VectorXf query = texts.embeddings.row(row).transpose().cast<float>();
  const RowMatrix<float> negatives = RelevanceNegatives(texts, rs.config);
  const QueryOptions options = QueryOptions::FromConfig(rs.config);
  const double threshold = options.alpha_threshold;

  const auto start = std::chrono::steady_clock::now();
  const std::vector<float> relevance =
      Relevance(scene.language, query, negatives, options.relevance_temperature);
  // --all-above R: every group passing R (several objects for one description), else the one
  // group query.selection picks.
  const bool all_above = FlagGiven("all_above");
  if (all_above && !(FLAGS_all_above >= 0 && FLAGS_all_above <= 1))
    throw Error("--all-above", "a relevance in [0, 1], got " + std::to_string(FLAGS_all_above));
  const std::vector<TextSelection> selections =
      all_above
          ? SelectAllAbove(scene, relevance, static_cast<float>(FLAGS_all_above))
          : std::vector<TextSelection>{SelectByRelevance(scene, relevance, options.selection)};
  const double select_ms =
      1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // --size WxH renders the masks at another resolution (the intrinsics scaled with it).
  int width = 0, height = 0;
  if (!FLAGS_size.empty()) {
    char x = 0;
    std::istringstream in(FLAGS_size);
    if (!(in >> width >> x >> height) || x != 'x' || !in.eof() || width <= 0 || height <= 0 ||
        width > 16384 || height > 16384)
      throw Error("--size", "expects WxH with sides in [1, 16384], got '" + FLAGS_size + "'");
  }
  const fs::path out = FLAGS_out.empty() ? run / "queries" / Slug(FLAGS_text) : fs::path(FLAGS_out);
  StagedDirectory staged(out, true);
  const Dataset& d = rs.dataset;
  const std::vector<int>& views = d.EvaluationViews();
  nlohmann::json j{{"text", FLAGS_text}, {"views", nlohmann::json::array()}};
  if (!all_above) {
    const TextSelection& s = selections[0];
    j["superg"] = s.superg;
    j["instance"] = s.instance;
    j["relevance"] = s.relevance;
    j["support"] = scene.support[s.superg];
    j["selected_superg"] = s.superg_count;
  } else {
    j["all_above"] = FLAGS_all_above;
    j["groups"] = nlohmann::json::array();
    for (const TextSelection& s : selections)
      j["groups"].push_back({{"superg", s.superg},
                             {"instance", s.instance},
                             {"relevance", s.relevance},
                             {"support", scene.support[s.superg]},
                             {"selected_superg", s.superg_count}});
  }
  double mask_ms = 0;
  for (int v : views) {
    const View& view = d.views[v];
    raster::RasterCamera camera = ToRasterCamera(view.camera, view.pose);
    cv::Mat image = view.rgb;
    if (width > 0) {
      const float sx = float(width) / camera.width, sy = float(height) / camera.height;
      camera.width = width, camera.height = height;
      camera.fx *= sx, camera.cx *= sx, camera.fy *= sy, camera.cy *= sy;
      cv::resize(view.rgb, image, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
    }
    // Red (one selection) or a colour per group: visible pixels; orange: what the rest of the
    // scene hides.
    cv::Mat shown = image * 0.7;
    nlohmann::json record{{"view", view.name}};
    for (size_t k = 0; k < selections.size(); ++k) {
      const auto t = std::chrono::steady_clock::now();
      const cv::Mat amodal =
          SelectionMask(scene.run.stage1, selections[k].keep_anchor, camera, threshold);
      mask_ms += 1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
      const cv::Mat visible =
          VisibleSelectionMask(scene.run.stage1, selections[k].keep_anchor, camera, threshold);
      shown = OverlayMask(OverlayMask(shown, amodal & ~visible, {1.0f, 0.6f, 0.1f}, 0.45f), visible,
                          all_above ? IdColor(static_cast<int>(k)) : cv::Vec3f(0.95f, 0.1f, 0.1f));
      const nlohmann::json counts{{"pixels", cv::countNonZero(amodal)},
                                  {"visible_pixels", cv::countNonZero(visible)}};
      if (all_above)
        record["groups"].push_back(counts);
      else
        record.update(counts);
    }
    WritePng(staged.path() / (Slug(view.name) + ".png"), shown);
    j["views"].push_back(record);
  }
  mask_ms /= views.size();
  j["select_ms"] = select_ms;
  j["mask_ms_per_view"] = mask_ms;
  j["text_to_mask_ms"] = select_ms + mask_ms;
  j["mask_size"] = {views.empty() ? 0 : (width > 0 ? width : d.views[views[0]].camera.width),
                    views.empty() ? 0 : (height > 0 ? height : d.views[views[0]].camera.height)};
  j["scene_state_mb"] = scene.bytes() / 1e6;
  j["peak_rss_mb"] = PeakResidentMb();
  WriteFileAtomic(staged.path() / "query.json", j.dump(2) + "\n");
  // --export DIR: the selection (every passing group together) as PLYs and masks.
  std::optional<StagedDirectory> exported;
  if (!FLAGS_export.empty()) {
    std::vector<uint8_t> keep(selections.empty() ? 0 : selections[0].keep_anchor.size(), 0);
    for (const TextSelection& s : selections)
      for (size_t a = 0; a < keep.size(); ++a) keep[a] |= s.keep_anchor[a];
    if (keep.empty()) throw Error("--export", "no group passes --all-above: nothing to export");
    exported.emplace(FLAGS_export, true);
    const SelectionExport e = ExportSelection(d, scene.run, keep, threshold, exported->path());
    std::cout << "  exported " << e.object_gaussians << " Gaussians of the selection and "
              << e.rest_gaussians << " of the rest, masks in " << e.views << " views, to "
              << FLAGS_export << "/\n";
  }
  staged.Commit();
  if (exported) exported->Commit();
  for (const TextSelection& s : selections)
    std::cout << std::fixed << std::setprecision(3) << "query \"" << FLAGS_text << "\": SuperG "
              << s.superg << " (relevance " << s.relevance << "), instance " << s.instance << " of "
              << s.superg_count << " SuperGs\n";
  if (all_above && selections.empty())
    std::cout << "query \"" << FLAGS_text << "\": no instance group has relevance above "
              << FLAGS_all_above << "\n";
  std::cout << std::fixed << std::setprecision(1) << "  text to mask " << select_ms + mask_ms
            << " ms per view (" << select_ms << " ms selection, " << mask_ms << " ms mask at "
            << j["mask_size"][0] << "x" << j["mask_size"][1] << "); scene state "
            << scene.bytes() / 1e6 << " MB, peak memory " << PeakResidentMb() << " MB\n  wrote "
            << out.string() << "/ (a PNG per " << (d.test.empty() ? "training" : "test")
            << " view, query.json)\n";
  return 0;
}

int RunEval(const Invocation& invocation) {
  if (FLAGS_run.empty()) throw Error("--run", "required: a run folder with stages 1 to 3");
  const std::string& p = FLAGS_protocol;
  if (p != "lerf-ovs" && p != "semantic" && p != "scannet" && p != "scannet-3d")
    throw Error("--protocol",
                "must be lerf-ovs, semantic, scannet or scannet-3d, got '" + FLAGS_protocol + "'");
  const fs::path run = FLAGS_run;
  const FolderLock hold(run, CommandLine());
  const RunScene rs = LoadRunScene(run, invocation);
  LanguageScene scene;
  LoadLanguageScene(run, &scene);
  const TextFeatures texts = QueryTextFeatures(rs.dataset, FLAGS_text_features);
  const fs::path out = run / "eval" / FLAGS_protocol;
  const EvalResult r = Evaluate(rs.dataset, scene, rs.config, FLAGS_protocol, texts, out);
  std::cout << std::fixed << std::setprecision(2) << "eval " << r.protocol << ": mIoU "
            << 100 * r.miou << ", mAcc" << (r.protocol == "lerf-ovs" ? "@0.25 " : " ")
            << 100 * r.macc << " over "
            << (r.protocol == "lerf-ovs" ? std::to_string(r.pairs) + " (frame, query) pairs"
                                         : std::to_string(r.classes.size()) + " classes")
            << std::setprecision(1) << "; " << 1000 * r.seconds_per_query
            << " ms per query, peak memory " << r.peak_rss_mb << " MB\n";
  for (const SubsetScore& s : r.subsets)
    std::cout << std::setprecision(2) << "  " << s.name << ": mIoU " << 100 * s.miou << ", mAcc "
              << 100 * s.macc << " over " << s.vertices << " vertices\n";
  if (r.unmapped_label_pixels > 0)
    std::cout << "  " << r.unmapped_label_pixels << " label pixels of "
              << r.unmapped_label_ids.size() << " raw ids the label tsv lacks were ignored\n";
  for (const AmodalScore& a : r.amodal)
    std::cout << std::setprecision(2) << "  partly hidden " << a.category << ": amodal IoU "
              << 100 * a.amodal_iou << " vs visible-only " << 100 * a.visible_only_iou
              << " (against its amodal mask)\n";
  std::cout << "  wrote " << out.string() << "/ (metrics.json, results.md, "
            << (r.protocol == "scannet-3d" ? "vertex_classes.ply" : "overlays/, masks/") << ")\n";
  return 0;
}

}  // namespace sg::cli
