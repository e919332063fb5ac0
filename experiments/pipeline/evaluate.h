// `supergseg eval`: the open-vocabulary protocols (LERF-OVS 3D selection, 2D semantic segmentation)
// on a trained run's test views.
//
// lerf-ovs (OpenGaussian's 3D selection): per (frame, query) pair, the categories of the frame's
// LERF label JSON as queries, the 3D selection's mask (experiments/pipeline/query.h) against the
// category's polygons; mIoU over pairs, mAcc = share of pairs with IoU > eval.acc_iou_threshold.
// On a scene with a partly hidden object and amodal ground truth (the synthetic scene's
// scene.json and gt/<view>_amodal.npy), its amodal and visible-only IoUs are reported as well.
//
// semantic (ScanNet protocol): per pixel the best class of the rendered language map against the
// semantic label images; per class IoU and recall summed over the test views, averaged over the
// classes present in the ground truth.
//
// Both write RUN/eval/<protocol>/ (metrics.json, results.md, overlays/ PNGs, and masks/: each
// scored mask or label map as a PNG) and report the time per query and the peak memory.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "experiments/pipeline/phase_report.h"
#include "experiments/pipeline/query.h"

namespace sg {

struct ClassScore {
  std::string name;
  double iou = 0,
         accuracy =
             0;    // lerf-ovs: mean IoU over frames, share of frames passing; semantic: IoU, recall
  int frames = 0;  // lerf-ovs: frames the category is labelled in; semantic: views it is present in
};

struct AmodalScore {
  std::string category;
  int frames = 0;
  double amodal_iou = 0;        // selection alone vs the amodal ground truth
  double visible_only_iou = 0;  // the selection's visible pixels vs the amodal ground truth
  double visible_iou = 0;       // the selection's visible pixels vs the visible ground truth
  double protocol_iou = 0;      // the protocol's mask (selection alone) vs the visible ground truth
};

struct EvalResult {
  std::string protocol;
  double miou = 0, macc = 0;
  int pairs = 0;  // lerf-ovs: (frame, query) pairs; semantic: test views
  std::vector<ClassScore> classes;
  std::vector<AmodalScore> amodal;  // lerf-ovs on scenes with amodal ground truth
  double seconds_per_query = 0;     // text to mask (lerf-ovs) or to label map (semantic), one view
  double scene_state_mb = 0, peak_rss_mb = 0;
};

EvalResult Evaluate(const Dataset& dataset, const LanguageScene& scene, const Config& config,
                    const std::string& protocol, const TextFeatures& texts,
                    const std::filesystem::path& out);

// IoU of two CV_8U masks (non-zero = in); 0 when both are empty.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

}  // namespace sg
