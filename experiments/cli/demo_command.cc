// The main job on the embedded synthetic scene. It generates the scene, reads it back through the
// same readers real data goes through, and writes what there is to look at; the training stages
// extend it as they land.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/dataset.h"
#include "core/io/file.h"
#include "core/io/folder_lock.h"
#include "core/io/image.h"
#include "core/io/json_file.h"
#include "core/io/npy.h"
#include "core/io/ply.h"
#include "core/mask_hierarchy.h"
#include "core/progress.h"
#include "core/synthetic/scene_writer.h"
#include "core/visualize.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/pipeline/document.h"
#include "experiments/pipeline/evaluate.h"
#include "experiments/pipeline/query.h"
#include "experiments/pipeline/run_report.h"
#include "experiments/pipeline/stage1.h"
#include "experiments/pipeline/stage2.h"
#include "experiments/pipeline/stage3.h"

namespace fs = std::filesystem;

namespace sg::cli {
namespace {

// One mask level as an id image (level ids are global rows; colours only need them distinct).
cv::Mat LevelImage(const LanguageMasks& masks, int level) {
  return ColorizeIds(masks.levels[level]);
}

struct HierarchyStats {
  double instances = 0, patches = 0, max_depth = 0, seconds = 0;
};

HierarchyStats MeasureHierarchy(const Dataset& d, const MaskHierarchyOptions& options) {
  HierarchyStats s;
  const auto start = std::chrono::steady_clock::now();
  for (int v : d.train) {
    const MaskHierarchy h = BuildMaskHierarchy(MasksFromLevels(d.LanguageFor(v)), options);
    s.instances += h.num_instances;
    s.patches += h.num_patches;
    if (h.num_patches > 0)
      s.max_depth = std::max<double>(s.max_depth, h.correlation.diagonal().maxCoeff());
  }
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  s.instances /= d.train.size();
  s.patches /= d.train.size();
  return s;
}

// A row of panels for one view: RGB, GT instances, SAM l and s levels, hierarchy patches,
// semantic GT, and the amodal mask of the partly hidden object over its visible mask.
cv::Mat ViewSheet(const Dataset& d, int v, int hidden_object, const MaskHierarchyOptions& options) {
  const View& view = d.views[v];
  const fs::path gt = d.root / "gt";
  std::vector<cv::Mat> panels{view.rgb};
  panels.push_back(ColorizeIds(ReadLabelImage(gt / (view.name + "_instance.png")) - 1));
  const LanguageMasks masks = d.LanguageFor(v);
  panels.push_back(LevelImage(masks, kLevelLarge));
  panels.push_back(LevelImage(masks, kLevelSmall));
  panels.push_back(ColorizeIds(BuildMaskHierarchy(MasksFromLevels(masks), options).patch_ids));
  cv::Mat semantic = d.SemanticFor(v);
  semantic.setTo(-1, semantic == d.class_map->ignore_label);
  panels.push_back(ColorizeIds(semantic));
  if (hidden_object >= 0) {
    const NpyArray visible = ReadNpy(gt / (view.name + "_visible.npy"));
    const NpyArray amodal = ReadNpy(gt / (view.name + "_amodal.npy"));
    const int H = view.camera.height, W = view.camera.width;
    const size_t offset = static_cast<size_t>(hidden_object) * H * W;
    cv::Mat vis(H, W, CV_8U, const_cast<uint8_t*>(visible.bytes.data() + offset));
    cv::Mat amo(H, W, CV_8U, const_cast<uint8_t*>(amodal.bytes.data() + offset));
    panels.push_back(
        OverlayMask(OverlayMask(view.rgb * 0.6, amo, {1.0f, 0.2f, 0.2f}), vis, {0.2f, 1.0f, 0.3f}));
  }
  return TileImages(panels, static_cast<int>(panels.size()));
}

// The seed points as small opaque Gaussians, a 3DGS PLY that opens in the usual splat viewers.
GaussianCloud SeedPointCloud(const Dataset& d) {
  GaussianCloud cloud;
  for (size_t i = 0; i < d.seed_points.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      cloud.positions.push_back(d.seed_points[i][k]);
      cloud.normals.push_back(0.0f);
      cloud.sh_dc.push_back(RgbToShDc(d.seed_colors[i][k]));
      cloud.log_scales.push_back(std::log(0.008f));
    }
    cloud.opacity_logits.push_back(3.0f);
    for (float q : {1.0f, 0.0f, 0.0f, 0.0f}) cloud.rotations.push_back(q);
  }
  return cloud;
}

}  // namespace

int RunDemo(const Invocation& invocation) {
  Config config = LoadRunConfig(invocation);
  if (FlagGiven("preset")) config.Set("synth.preset", FLAGS_preset, "--preset");
  if (FlagGiven("seed")) config.Set("synth.seed", std::to_string(FLAGS_seed), "--seed");
  if (FLAGS_out.empty()) throw Error("--out", "required: the run folder to write");

  const FolderLock hold(FLAGS_out, CommandLine());
  StagedDirectory run(FLAGS_out, FLAGS_overwrite);
  const fs::path scene_dir = run.path() / "scene";
  std::cout << "[demo 1/7] synthetic scene: preset " << config.GetString("synth.preset")
            << ", seed " << config.GetInt("synth.seed") << "\n";
  synthetic::SynthOptions synth;
  synth.preset = config.GetString("synth.preset");
  synth.seed = static_cast<uint64_t>(config.GetInt("synth.seed"));
  Progress progress("  rendering view");
  synth.progress = [&](int done, int total) { progress.Update(done, total); };
  synthetic::GenerateSyntheticScene(scene_dir, synth);

  std::cout << "[demo 2/7] reading it back through the dataset readers\n";
  const Dataset d = LoadDataset(scene_dir);
  std::string description = DescribeDataset(d);
  const std::string staged = run.path().string(), final_path = run.final_path().string();
  for (size_t at; (at = description.find(staged)) != std::string::npos;)
    description.replace(at, staged.size(), final_path);
  std::cout << description;

  const MaskHierarchyOptions hierarchy = MaskHierarchyOptions::FromConfig(config);
  const HierarchyStats hs = MeasureHierarchy(d, hierarchy);
  std::ostringstream hierarchy_line;
  hierarchy_line << std::fixed << std::setprecision(1) << "mask hierarchy: " << hs.instances
                 << " instance masks and " << hs.patches
                 << " part patches per training view, up to " << hs.max_depth << " nested masks ("
                 << std::setprecision(3) << hs.seconds / d.train.size() << " s per view)";
  std::cout << "  " << hierarchy_line.str() << "\n";

  std::cout << "[demo 3/7] previews\n";
  const nlohmann::json scene = ReadJsonFile(scene_dir / "scene.json");
  const int hidden = scene.value("partly_hidden_object", -1);
  const fs::path previews = run.path() / "previews";
  std::vector<std::string> sheets;
  std::vector<int> shown(d.test.begin(), d.test.begin() + std::min<size_t>(4, d.test.size()));
  for (size_t i = 0; i < std::min<size_t>(2, d.train.size()); ++i)
    shown.push_back(d.train[i * d.train.size() / 2]);
  for (int v : shown) {
    const std::string file = d.views[v].name + "_sheet.png";
    WritePng(previews / file, ViewSheet(d, v, hidden, hierarchy));
    sheets.push_back(file);
  }
  WriteGaussianPly(previews / "seed_points.ply", SeedPointCloud(d));
  config.Save(run.path() / "config.yaml");

  Document md("Demo run");
  md.Text("Synthetic scene, preset `" + config.GetString("synth.preset") + "`, seed " +
          std::to_string(config.GetInt("synth.seed")) + ", read back through the dataset readers.");
  md.Preformatted(description);
  md.Text(hierarchy_line.str() + ".");
  md.Text(
      "Each sheet, left to right: RGB, ground-truth instances, SAM masks at level l, SAM masks at "
      "level s, the part patches of the mask hierarchy, ground-truth semantic classes, and the "
      "partly hidden object (green: visible, red: hidden part of its amodal mask).");
  std::vector<std::pair<fs::path, std::string>> sheet_images;
  for (const std::string& file : sheets) sheet_images.emplace_back("previews/" + file, file);
  md.Images(sheet_images);
  md.Text("`previews/seed_points.ply`: the COLMAP seed points as small Gaussians (3DGS PLY).");

  std::cout << "[demo 4/7] stage 1: " << config.GetInt("stage1.iterations") << " iterations\n";
  const Stage1Result s1 = TrainStage1(d, config, run.path());
  const Stage1Evaluation& e1 = s1.evaluation;
  std::ostringstream s1_line;
  s1_line << std::fixed << std::setprecision(2) << "stage 1: " << s1.anchors << " anchors after "
          << s1.iterations << " iterations in " << std::setprecision(0) << s1.seconds
          << " s; test PSNR " << std::setprecision(2) << e1.mean_psnr << " dB, instance ARI "
          << std::setprecision(3) << e1.mean_instance_ari << ", part ARI " << e1.mean_part_ari;
  std::cout << "  " << s1_line.str() << "\n";
  // Two test views' previews of a stage's folder.
  auto previews_of = [&](const std::string& stage) {
    std::vector<std::pair<fs::path, std::string>> images;
    const std::vector<int>& views = d.EvaluationViews();
    for (size_t i = 0; i < std::min<size_t>(2, views.size()); ++i) {
      const View& view = d.views[views[i]];
      images.emplace_back(stage + "/previews/" + view.FileStem() + ".png", view.name);
    }
    return images;
  };
  md.Heading("Stage 1")
      .Text(s1_line.str() + " (`stage1/summary.md`; checkpoint `checkpoints/stage1.ckpt`).")
      .Images(previews_of("stage1"))
      .Text(
          "Each stage-1 preview: render, image, instance features, hierarchical features (PCA "
          "colours).");

  std::cout << "[demo 5/7] stage 2: " << config.GetString("stage2.clustering")
            << " clustering into " << config.GetInt("stage2.num_superg") << " SuperGs\n";
  const Stage2Result s2 = TrainStage2(d, config, run.path());
  std::ostringstream s2_line;
  s2_line << std::fixed << std::setprecision(0) << "stage 2: " << s2.anchors << " anchors -> "
          << s2.superg << " SuperGs -> " << s2.instances << " instances, " << s2.parts
          << " parts in " << s2.seconds << " s; purity " << std::setprecision(3) << s2.purity
          << ", instance ARI " << s2.instance_ari;
  std::cout << "  " << s2_line.str() << "\n";
  md.Heading("Stage 2")
      .Text(s2_line.str() + " (`stage2/summary.md`; checkpoint `checkpoints/stage2.ckpt`).")
      .Images(previews_of("stage2"))
      .Text(
          "Each stage-2 preview: image, SuperGs, instances, parts. `stage2/superg.ply`, "
          "`instances.ply`, `parts.ply` open in 3DGS viewers.");

  std::cout << "[demo 6/7] stage 3: " << config.GetString("stage3.method") << " language field, "
            << config.GetInt("stage3.iterations") << " iterations\n";
  const Stage3Result s3 = TrainStage3(d, config, run.path());
  std::ostringstream s3_line;
  s3_line << std::fixed << std::setprecision(1) << "stage 3: " << s3.superg
          << " SuperG language features from " << s3.views << " views in " << s3.seconds
          << " s (weights " << s3.weights_seconds << " s, fit " << s3.fit_seconds
          << " s); mean 1 - cos " << std::setprecision(4) << s3.loss;
  std::cout << "  " << s3_line.str() << "\n";
  md.Heading("Stage 3").Text(s3_line.str() +
                             " (`stage3/summary.md`; checkpoint `checkpoints/stage3.ckpt`).");

  std::cout << "[demo 7/7] evaluation on the test views\n";
  LanguageScene language;
  LoadLanguageScene(run.path(), &language);
  const TextFeatures texts = QueryTextFeatures(d, "");
  std::vector<Document::Row> table;
  std::string amodal_line;
  for (const std::string protocol : {"lerf-ovs", "semantic"}) {
    const EvalResult e =
        Evaluate(d, language, config, protocol, texts, run.path() / "eval" / protocol);
    table.push_back({protocol == "lerf-ovs" ? "3D selection (LERF-OVS, mAcc@0.25)"
                                            : "2D semantic (ScanNet protocol)",
                     Fixed(100 * e.miou, 2), Fixed(100 * e.macc, 2),
                     Fixed(1000 * e.seconds_per_query, 1)});
    for (const AmodalScore& a : e.amodal) {
      std::ostringstream line;
      line << std::fixed << std::setprecision(2) << "partly hidden " << a.category
           << ": amodal IoU " << 100 * a.amodal_iou << " against its amodal mask, visible-only "
           << 100 * a.visible_only_iou;
      amodal_line = line.str();
    }
  }
  const Document::Row header{"protocol", "mIoU", "mAcc", "ms per query"};
  std::cout << "\n"
            << MarkdownTable(header, table)
            << (amodal_line.empty() ? "" : "\n" + amodal_line + "\n");
  md.Heading("Evaluation").Table(header, table);
  if (!amodal_line.empty()) md.Text(amodal_line + ".");
  md.Text(
      "Per query and class: `eval/lerf-ovs/results.md`, `eval/semantic/results.md`, with "
      "overlays.");
  WriteFileAtomic(run.path() / "summary.md", md.ToMarkdown());
  RunReportOptions report;
  report.name = fs::absolute(run.final_path()).lexically_normal().filename().string();
  WriteRunReport(run.path(), report);
  run.Commit();
  std::cout << "  wrote " << sheets.size() << " preview sheets to "
            << (run.final_path() / "previews").string()
            << "\n  summary: " << (run.final_path() / "summary.md").string()
            << "\n  report: " << (run.final_path() / "report.html").string()
            << " (and report.md)\n";
  return 0;
}

}  // namespace sg::cli
