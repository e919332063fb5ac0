// Stage 1 (`supergseg train --stage 1`): Scaffold-GS neural Gaussians with the instance and
// hierarchical feature fields, trained on the training loop (core/optim/training_loop.h) over one
// Stage1ViewCost per training view, with Scaffold-GS's anchor growing and pruning, checkpoints and
// exact resumption (stage1_checkpoint.h); then the test views are rendered and the fields
// evaluated (stage1_evaluation.h).
//
// A run folder holds config.yaml, the checkpoints and stage1/ (metrics.json, summary.md,
// config.yaml, previews/).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "core/mask_hierarchy.h"
#include "core/phase_profile.h"
#include "experiments/pipeline/stage1_checkpoint.h"
#include "experiments/pipeline/stage1_evaluation.h"
#include "losses/costs/stage1_view_cost.h"
#include "losses/plugins/view_loss.h"

namespace sg {

struct Stage1Options {
  std::filesystem::path resume;  // a stage-1 checkpoint to continue from, or empty
  int stop_after = -1;           // leave after this iteration's checkpoint, without outputs
  bool show_progress = true;
};

// What training needs from the scene, read and checked before anything is written: the losses
// that apply (the mask losses need SAM masks), the target images and the mask hierarchies.
struct Stage1Inputs {
  const Dataset* dataset = nullptr;
  std::vector<std::unique_ptr<ViewLoss>> losses;
  std::vector<Stage1ViewCost::Term> terms;  // the trained ones, in stage1.losses order
  std::vector<std::vector<float>> targets;  // per training view, planar RGB
  std::vector<MaskHierarchy> hierarchies;   // per training view, when a term needs masks
  bool needs_masks = false;
};
Stage1Inputs PrepareStage1(const Dataset& dataset, const Config& config);

struct Stage1Result {
  int iterations = 0;
  int anchors = 0;
  double seconds = 0, train_seconds = 0;
  double voxel_size = 0;
  std::vector<std::string> losses;            // the terms trained
  double final_loss = 0;                      // smoothed total at the end
  std::map<std::string, double> final_terms;  // smoothed, unweighted, by loss name
  Stage1Evaluation evaluation;
  bool stopped_early = false;
  PhaseProfile phases;  // of this session's steps
  int64_t profiled_steps = 0;
};

Stage1Result TrainStage1(const Stage1Inputs& inputs, const Config& config,
                         const std::filesystem::path& run, const Stage1Options& options = {});
// PrepareStage1, then TrainStage1.
Stage1Result TrainStage1(const Dataset& dataset, const Config& config,
                         const std::filesystem::path& run, const Stage1Options& options = {});

}  // namespace sg
