// Hierarchical partition of overlapping SAM masks (OmniSeg3D): non-overlapping instance masks M for
// whole objects, and part patches P (pixels sharing one mask-membership signature) with their
// correlation matrix, correlation(p, q) = number of masks that patches p and q share.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "core/io/langsplat.h"

namespace sg {

class Config;

struct MaskHierarchyOptions {
  double containment = 0.9;   // a mask this much inside a larger one is nested into it (OmniSeg3D)
  int min_patch_pixels = 20;  // smaller patches are ignored (OmniSeg3D-GS)

  // stage1.mask_merge_coverage, stage1.hier_min_patch_pixels
  static MaskHierarchyOptions FromConfig(const Config& config);
};

struct MaskHierarchy {
  cv::Mat instance_ids;  // CV_32S, H x W: index into the instance masks M, -1 for none
  cv::Mat patch_ids;     // CV_32S, H x W: index into the patches P, -1 for none or ignored
  int num_instances = 0;
  int num_patches = 0;
  std::vector<int> instance_source;  // per instance: index of the input mask it comes from
  std::vector<int> patch_instance;   // per patch: its instance, -1 if it lies in none
  std::vector<int> patch_pixels;     // per patch: pixel count
  Eigen::MatrixXi correlation;       // num_patches x num_patches, diagonal = masks covering p
};

// `masks` are CV_8U (0 / non-zero), all of one size. Steps: sort by area; from the smallest up, a
// mask covered more than `containment` by a larger one is OR-ed into it, which makes the masks
// nested; the masks nested in no other are the instances (where two overlap, the smaller wins);
// the distinct membership signatures of the pixels are the patches.
MaskHierarchy BuildMaskHierarchy(const std::vector<cv::Mat>& masks,
                                 const MaskHierarchyOptions& options = {});

// Every mask of every level of a LangSplat mask set, as binary masks (index = feature row).
std::vector<cv::Mat> MasksFromLevels(const LanguageMasks& masks);

}  // namespace sg
