// Stage 1 (`supergseg train --stage 1`): Scaffold-GS neural Gaussians with the instance and
// hierarchical feature fields, trained with the Adam driver over one Stage1ViewCost per training
// view, with Scaffold-GS's anchor growing and pruning, checkpoints and exact resumption; then the
// test views are rendered and the fields evaluated.
//
// A run folder holds config.yaml, checkpoints/stage1_<iteration>.ckpt (every
// stage1.checkpoint_every iterations), checkpoints/stage1.ckpt (the final one, which stage 2
// reads) and stage1/ (metrics.json, summary.md, previews/).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "core/optim/parameter_store.h"

namespace sg {

struct Stage1Options {
  std::filesystem::path resume;  // a stage-1 checkpoint to continue from, or empty
  int stop_after = -1;           // for tests: leave after this iteration's checkpoint, no outputs
  bool show_progress = true;
};

struct Stage1ViewMetrics {
  std::string view;
  double psnr = 0;
  double instance_ari = -1;  // -1 when the scene has no ground truth ids
  double part_ari = -1;      // mean over the view's objects with parts; -1 when none
  std::map<int, double> part_ari_of_object;  // ground-truth object id -> its part ARI in the view
};

// One object's part ARI over the test views that show it with two or more parts.
struct Stage1ObjectMetrics {
  int object = -1;
  std::string category;  // from the scene's scene.json, when it has one
  int views = 0;
  double part_ari = 0;
};

struct Stage1Result {
  int iterations = 0;
  int anchors = 0;
  double seconds = 0;
  double voxel_size = 0;
  std::vector<std::string> losses;  // the terms trained
  std::vector<Stage1ViewMetrics> views;
  double mean_psnr = 0, mean_instance_ari = -1, mean_part_ari = -1;
  std::vector<Stage1ObjectMetrics> objects;  // by object id; empty without ground-truth parts
  bool stopped_early = false;
};

std::filesystem::path Stage1CheckpointPath(const std::filesystem::path& run);  // the final one
// The latest intermediate or final stage-1 checkpoint in a run, or empty.
std::filesystem::path LatestStage1Checkpoint(const std::filesystem::path& run);

Stage1Result TrainStage1(const Dataset& dataset, const Config& config,
                         const std::filesystem::path& run, const Stage1Options& options = {});

// Renders the test views of a trained model: PSNR, and with ground-truth ids (the synthetic
// scene's gt/ folder) the adjusted Rand index of the instance features grouped at cosine
// > tau_Ins = 0.8 against the objects, and of the hierarchical features grouped at > tau_Hier =
// 0.9 within each object that has parts against its parts. Writes preview PNGs (render, image,
// instance and hierarchical PCA colours) into `previews` when it is not empty.
std::vector<Stage1ViewMetrics> EvaluateStage1(const Dataset& dataset, const ParameterStore& store,
                                              const Config& config,
                                              const std::filesystem::path& previews);

}  // namespace sg
