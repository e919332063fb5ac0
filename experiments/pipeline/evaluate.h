// `supergseg eval`: the open-vocabulary protocols (LERF-OVS 3D selection, 2D semantic segmentation,
// ScanNet's 2D and 3D protocols) on a trained run.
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
// scannet (the SuperGSeg paper's ScanNet protocol): the semantic protocol on a ScanNet scene's test
// frames, against label-filt mapped to the 20 benchmark classes, the 20 class names' text
// embeddings as the classes; label pixels whose raw id the tsv lacks are ignored and counted.
//
// scannet-3d (OpenGaussian's ScanNet numbers): the mesh vertices' classes, for the 19, 15 and 10
// class subsets (experiments/pipeline/vertex_labels.h); mIoU and mAcc are the 19 classes'.
//
// Each writes RUN/eval/<protocol>/ (metrics.json, results.md; the 2D protocols overlays/ PNGs and
// masks/: each scored mask or label map as a PNG; scannet-3d vertex_classes.ply) and reports the
// time per query and the peak memory.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/dataset.h"
#include "experiments/pipeline/class_tally.h"
#include "experiments/pipeline/phase_report.h"
#include "experiments/pipeline/query.h"
#include "experiments/pipeline/vertex_labels.h"

namespace sg {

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
  int pairs = 0;  // lerf-ovs: (frame, query) pairs; semantic, scannet: test views; 3d: vertices
  std::vector<ClassScore> classes;
  std::vector<AmodalScore> amodal;   // lerf-ovs on scenes with amodal ground truth
  std::vector<SubsetScore> subsets;  // scannet-3d: OpenGaussian's 19, 15 and 10 classes
  // scannet: label pixels whose raw id the tsv lacks (ignored), and those ids
  int64_t unmapped_label_pixels = 0;
  std::vector<int> unmapped_label_ids;
  // text to mask (lerf-ovs), to label map (semantic, scannet; one view), to all vertices' classes
  // (scannet-3d, one subset)
  double seconds_per_query = 0;
  double scene_state_mb = 0, peak_rss_mb = 0;
};

EvalResult Evaluate(const Dataset& dataset, const LanguageScene& scene, const Config& config,
                    const std::string& protocol, const TextFeatures& texts,
                    const std::filesystem::path& out);

// IoU of two CV_8U masks (non-zero = in); 0 when both are empty.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

}  // namespace sg
