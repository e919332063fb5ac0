// Stage-1 evaluation on the test views of a trained model: PSNR, and with ground-truth ids (the
// synthetic scene's gt/ folder) the adjusted Rand index of the instance features grouped at
// cosine > tau_Ins against the objects, and of the hierarchical features grouped at > tau_Hier
// within each object that has parts against its parts (tau_Ins, tau_Hier: query.tau_ins and
// query.tau_hier, the SuperG graph's thresholds).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "core/optim/parameter_store.h"

namespace sg {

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

struct Stage1Evaluation {
  std::vector<Stage1ViewMetrics> views;
  double mean_psnr = 0, mean_instance_ari = -1, mean_part_ari = -1;  // -1: no view has one
  std::vector<Stage1ObjectMetrics> objects;  // by object id; empty without ground-truth parts
};

struct Stage1EvaluationOptions {
  double tau_ins = 0.8, tau_hier = 0.9;  // query.tau_ins, query.tau_hier
  // An object's part ARI in a view needs this many of its pixels there: fewer give a score
  // dominated by boundary pixels (stage1.eval_min_object_pixels).
  int min_object_pixels = 20;
  static Stage1EvaluationOptions FromConfig(const Config& config);
};

// Writes preview PNGs (render, image, instance and hierarchical PCA colours) into `previews`
// when it is not empty.
Stage1Evaluation EvaluateStage1(const Dataset& dataset, const ParameterStore& store,
                                const Stage1EvaluationOptions& options,
                                const std::filesystem::path& previews);

// The mean of the values that are not negative (-1 when there are none).
double MeanOfScores(const std::vector<double>& values);

}  // namespace sg
