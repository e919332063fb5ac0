// Stage 3 (`supergseg train --stage 3`): distils the CLIP features of the SAM masks onto the
// SuperGs with the configured language method (stage3.method), everything of stages 1 and 2
// frozen. Each training view's pixel-to-SuperG weights are rendered once (its pixels under an
// instance mask of the OmniSeg3D hierarchy, each target being that mask's CLIP feature).
//
// Reads RUN/checkpoints/stage{1,2}.ckpt; writes RUN/checkpoints/stage3.ckpt and RUN/stage3/
// (metrics.json, summary.md, config.yaml, previews/<view>.png of the language map).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "core/model/superg_set.h"
#include "core/model/superg_weights.h"
#include "experiments/language/language_method.h"
#include "experiments/pipeline/stage2.h"

namespace sg {

std::filesystem::path Stage3CheckpointPath(const std::filesystem::path& run);

// The association the language map is rendered through (stage3.association): "hard" replaces a
// soft one by the hard assignment; "soft" keeps what stage 2 stored, which is hard for clustering
// methods without an association. Checkpoint 3 records the outcome as its "association".
void ChooseAssociation(const std::string& mode, SuperGSet* superg);

struct Stage3Result {
  std::string method;
  std::string association;  // soft or hard, as used
  int superg = 0, views = 0;
  int64_t supervised_pixels = 0;
  double entries_per_pixel = 0;  // mean SuperGs per supervised pixel
  double weights_bytes = 0;      // the stored weights of all training views
  double weights_seconds = 0, fit_seconds = 0, seconds = 0;
  double loss = 0;  // mean 1 - cos over the training views after fitting
  std::map<std::string, double> method_details;  // LanguageMethod::Diagnostics
  // LanguageField::kSupport over the SuperGs: quartiles, and how many have less than one pixel's.
  std::vector<double> support_quartiles;
  int unsupported = 0;
  bool stopped_early = false;
};

// A training view's supervision: the pixels under an instance mask, with the mask's CLIP feature.
// Empty rows when the view has no masks.
LanguageViewTargets BuildLanguageTargets(const Dataset& dataset, int view,
                                         const ParameterStore& stage1, const SuperGSet& superg,
                                         const Config& config);

// The problem every language method sees, from the training views.
LanguageProblem BuildLanguageProblem(const Dataset& dataset, const SuperGRun& run,
                                     const Config& config, double* seconds = nullptr);

// Resumes from options.resume (an intermediate stage-3 checkpoint) when it is set; leaves
// without outputs, result.stopped_early set, after options.stop_after.
Stage3Result TrainStage3(const Dataset& dataset, const Config& config,
                         const std::filesystem::path& run, const StageRunOptions& options = {});

}  // namespace sg
