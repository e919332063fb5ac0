// `supergseg train --stage N`: trains one stage into a run folder. Stage 1 reads a scene (--data,
// or scene.path, or the synthetic scene generated into RUN/scene when both are empty); --resume
// continues a stage from the run's latest checkpoint of it with the config saved in it.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/dataset.h"
#include "core/error.h"
#include "core/io/checkpoint.h"
#include "core/io/folder_lock.h"
#include "core/synthetic/scene_writer.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"
#include "experiments/cli/run_config.h"
#include "experiments/language/language_method.h"
#include "experiments/pipeline/stage1.h"
#include "experiments/pipeline/stage2.h"
#include "experiments/pipeline/stage3.h"
#include "losses/plugins/loss_registry.h"

namespace fs = std::filesystem;

namespace sg::cli {
namespace {

fs::path SceneFor(const Config& config, const fs::path& run) {
  if (!FLAGS_data.empty()) return FLAGS_data;
  if (!config.GetString("scene.path").empty()) return config.GetString("scene.path");
  const fs::path scene = run / "scene";
  if (!fs::exists(scene / "split.json")) {
    std::cout << "train: no --data or scene.path; generating the synthetic scene (preset "
              << config.GetString("synth.preset") << ", seed " << config.GetInt("synth.seed")
              << ") into " << scene.string() << "\n";
    synthetic::SynthOptions synth;
    synth.preset = config.GetString("synth.preset");
    synth.seed = static_cast<uint64_t>(config.GetInt("synth.seed"));
    synth.overwrite = true;
    synthetic::GenerateSyntheticScene(scene, synth);
  }
  return scene;
}

// The config saved in a checkpoint with this invocation's --set overrides on top (e.g. more
// iterations), announced.
Config ResumedConfig(int stage, const fs::path& checkpoint, const Invocation& invocation) {
  ParameterStore unused;
  const CheckpointInfo info = ReadCheckpoint(checkpoint, &unused);
  const auto it = info.metadata.find("config");
  if (it == info.metadata.end()) throw Error(checkpoint, "checkpoint lacks its config");
  Config config = Config::FromYamlText(it->second, checkpoint.string());
  config.ApplyOverrides(invocation.overrides);
  ValidatePluginNames(config);
  std::cout << "train: resuming stage " << stage << " from " << checkpoint.string()
            << " (iteration " << info.iteration << ")\n";
  return config;
}

int TrainStage1Command(const Invocation& invocation) {
  const fs::path run = FLAGS_out;
  const FolderLock hold(run, CommandLine());
  Config config;
  Stage1Options options;
  if (FLAGS_resume) {
    options.resume = LatestStage1Checkpoint(run);
    if (options.resume.empty())
      throw Error("--resume", "no stage-1 checkpoint in " + (run / "checkpoints").string());
    config = ResumedConfig(1, options.resume, invocation);
  } else {
    config = LoadRunConfig(invocation);
    if (!LatestStage1Checkpoint(run).empty() && !FLAGS_overwrite)
      throw Error(run,
                  "already holds a stage-1 run; pass --resume to continue it or --overwrite to "
                  "start again");
  }
  MakeStage1Losses(config);  // a bad loss list fails before the scene is read
  const Dataset d = LoadDataset(SceneFor(config, run), DatasetOptions::FromConfig(config));
  // Every input is read and checked (masks, hierarchies) before anything is written into RUN.
  const Stage1Inputs inputs = PrepareStage1(d, config);
  if (FLAGS_overwrite && !FLAGS_resume) {
    fs::remove_all(run / "checkpoints");
    fs::remove_all(run / "stage1");
  }
  fs::create_directories(run);
  // The later stages, queries and evaluations read the scene from the saved config.
  if (!FLAGS_data.empty())
    config.Set("scene.path", nlohmann::json(fs::absolute(FLAGS_data).string()).dump(), "--data");
  config.Save(run / "config.yaml");
  std::cout << "train: stage 1 on " << d.root.string() << ": " << d.train.size()
            << " training views, " << d.test.size() << " test views, "
            << config.GetInt("stage1.iterations") << " iterations\n";
  const Stage1Result r = TrainStage1(inputs, config, run, options);
  const Stage1Evaluation& e = r.evaluation;
  std::cout << std::fixed << std::setprecision(2) << "  " << r.anchors << " anchors after "
            << r.iterations << " iterations in " << r.seconds << " s; test PSNR " << e.mean_psnr
            << " dB";
  if (e.mean_instance_ari >= 0)
    std::cout << std::setprecision(3) << ", instance ARI " << e.mean_instance_ari;
  if (e.mean_part_ari >= 0) std::cout << ", part ARI " << e.mean_part_ari;
  std::cout << "\n  wrote " << Stage1CheckpointPath(run).string() << " and "
            << (run / "stage1").string() << "/ (metrics.json, summary.md, previews/)\n";
  return 0;
}

// Later stages read the run's saved config (its scene and earlier settings) unless --config is
// given; --set overrides apply on top.
Config LaterStageConfig(const Invocation& invocation, const fs::path& run) {
  if (!FLAGS_config.empty() || !fs::exists(run / "config.yaml")) return LoadRunConfig(invocation);
  Config config = Config::FromFile(run / "config.yaml");
  config.ApplyOverrides(invocation.overrides);
  ValidatePluginNames(config);
  return config;
}

// A later stage's config and how it runs: with --resume, from the stage's latest intermediate
// checkpoint and the config saved in it.
StageRunOptions LaterStageRun(int stage, const Invocation& invocation, const fs::path& run,
                              Config* config) {
  StageRunOptions options;
  if (!FLAGS_resume) {
    *config = LaterStageConfig(invocation, run);
    return options;
  }
  options.resume = LatestIntermediateCheckpoint(run, stage);
  if (options.resume.empty())
    throw Error("--resume", "no intermediate stage-" + std::to_string(stage) + " checkpoint in " +
                                (run / "checkpoints").string() + " (stage" + std::to_string(stage) +
                                ".checkpoint_every)");
  *config = ResumedConfig(stage, options.resume, invocation);
  return options;
}

// Stage 2 reads the run's saved config (its scene and stage-1 settings) unless --config is
// given; --set overrides apply on top, e.g. --set stage2.clustering=kmeans. The config it ran
// with goes to RUN/stage2/config.yaml, so RUN/config.yaml stays the run's base.
int TrainStage2Command(const Invocation& invocation) {
  const fs::path run = FLAGS_out;
  const FolderLock hold(run, CommandLine());
  Config config;
  const StageRunOptions options = LaterStageRun(2, invocation, run, &config);
  if (!fs::exists(Stage1CheckpointPath(run)))
    throw Error(Stage1CheckpointPath(run),
                "missing: run `supergseg train --stage 1 --out " + run.string() + "` first");
  const Dataset d = LoadDataset(SceneFor(config, run), DatasetOptions::FromConfig(config));
  std::cout << "train: stage 2 (" << config.GetString("stage2.clustering")
            << ", S = " << config.GetInt("stage2.num_superg") << ") on " << run.string() << "\n";
  const Stage2Result r = TrainStage2(d, config, run, options);
  std::cout << std::fixed << std::setprecision(1) << "  " << r.anchors << " anchors -> " << r.superg
            << " SuperGs -> " << r.instances << " instances, " << r.parts << " parts in "
            << r.seconds << " s";
  if (r.purity >= 0)
    std::cout << std::setprecision(3) << "; purity " << r.purity << ", instance ARI "
              << r.instance_ari;
  std::cout << "\n  wrote " << Stage2CheckpointPath(run).string() << " and "
            << (run / "stage2").string() << "/ (metrics.json, summary.md, previews/, superg.ply)\n";
  return 0;
}

// Stage 3 reads the run's saved config like stage 2, and writes RUN/stage3/config.yaml.
int TrainStage3Command(const Invocation& invocation) {
  const fs::path run = FLAGS_out;
  const FolderLock hold(run, CommandLine());
  Config config;
  const StageRunOptions options = LaterStageRun(3, invocation, run, &config);
  LanguageMethods().Require(config.GetString("stage3.method"),
                            "stage3.method")(config);  // bad settings fail here
  if (!fs::exists(Stage2CheckpointPath(run)))
    throw Error(Stage2CheckpointPath(run),
                "missing: run `supergseg train --stage 2 --out " + run.string() + "` first");
  const Dataset d = LoadDataset(SceneFor(config, run), DatasetOptions::FromConfig(config));
  std::cout << "train: stage 3 (" << config.GetString("stage3.method") << ", "
            << config.GetInt("stage3.iterations") << " iterations, "
            << config.GetString("stage3.association") << " association) on " << run.string()
            << "\n";
  const Stage3Result r = TrainStage3(d, config, run, options);
  std::cout << std::fixed << std::setprecision(1) << "  " << r.superg << " SuperG features from "
            << r.views << " views (" << r.supervised_pixels << " pixels, " << std::setprecision(2)
            << r.entries_per_pixel << " SuperGs per pixel, weights " << std::setprecision(1)
            << r.weights_bytes / 1e6 << " MB in " << r.weights_seconds << " s); fit "
            << r.fit_seconds << " s, total " << r.seconds << " s; mean 1 - cos "
            << std::setprecision(4) << r.loss << "\n  wrote " << Stage3CheckpointPath(run).string()
            << " and " << (run / "stage3").string() << "/ (metrics.json, summary.md, previews/)\n";
  return 0;
}

}  // namespace

int RunTrain(const Invocation& invocation) {
  if (FLAGS_out.empty()) throw Error("--out", "required: the run folder");
  switch (FLAGS_stage) {
    case 1:
      return TrainStage1Command(invocation);
    case 2:
      return TrainStage2Command(invocation);
    case 3:
      return TrainStage3Command(invocation);
    default:
      throw Error("--stage", "must be 1, 2 or 3, got " + std::to_string(FLAGS_stage));
  }
}

}  // namespace sg::cli
