// Stage 2 (`supergseg train --stage 2`): clusters the stage-1 anchors into Super-Gaussians with
// the configured plugin (stage2.clustering: learned, kmeans, vccs, per_anchor), groups the SuperGs
// into instances and parts (core/model/superg_set.h), and writes checkpoint 2 with what
// stage 3, queries and clicks need; then scores the result against the scene's ground truth when
// it has one, and writes pictures and PLYs.
//
// Reads RUN/checkpoints/stage1.ckpt; writes RUN/checkpoints/stage2.ckpt and RUN/stage2/
// (metrics.json, summary.md, previews/<view>.png, superg.ply).
#pragma once

#include <filesystem>
#include <string>

#include "clustering/clustering_method.h"
#include "core/config/config.h"
#include "core/dataset.h"
#include "core/model/superg_set.h"
#include "experiments/pipeline/run_folder.h"

namespace sg {

struct Stage2Result {
  std::string clustering;
  int anchors = 0, superg = 0, instances = 0, parts = 0;
  double seconds = 0, clustering_seconds = 0;
  // Against the ground truth (-1 without it): the fraction of labelled anchors whose SuperG's
  // majority object is their own, and the adjusted Rand index of the instance groups over them.
  double purity = -1, instance_ari = -1;
  int labelled_anchors = 0;
  bool stopped_early = false;
};

std::filesystem::path Stage2CheckpointPath(const std::filesystem::path& run);

// Resumes from options.resume (an intermediate stage-2 checkpoint) when it is set; leaves
// without outputs, result.stopped_early set, after options.stop_after.
Stage2Result TrainStage2(const Dataset& dataset, const Config& config,
                         const std::filesystem::path& run, const StageRunOptions& options = {});

// The anchors of a stage-1 store as the clustering sees them, per stage2.features: positions and
// f^g always; then nothing (xyz_geometry), the decoded instance features (plus_instance), the
// decoded hierarchical features (plus_hierarchical), or f^s (all: the paper's full model, whose
// F_varphi reads f^s); instance and hierarchical features come from `segmentation` (the anchors'
// lifted features, LiftAnchorSegmentation).
AnchorFeatures ClusteringInputs(const ParameterStore& stage1, const std::string& features,
                                const AnchorSegmentation& segmentation);

// Both checkpoints of a run, read and checked.
struct SuperGRun {
  ParameterStore stage1, stage2;
  SuperGSet superg;
};
void LoadSuperGRun(const std::filesystem::path& run, SuperGRun* out);

}  // namespace sg
