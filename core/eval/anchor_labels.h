// Ground-truth labels of 3D points (anchors) from a scene's per-view ground truth (the synthetic
// scene's gt/ folder): each point votes, in every view where it projects inside the image onto a
// surface at its own depth (within `depth_tolerance` x depth), for the id found there; the majority
// wins, and points seen nowhere get -1.
#pragma once

#include <string>
#include <vector>

#include "core/dataset.h"
#include "core/model/mlp.h"

namespace sg {

// `kind`: "instance" or "part" (gt/<view>_<kind>.png, id + 1 with 0 for none). Returns an empty
// vector when the scene has no such ground truth.
std::vector<int> PointGroundTruth(const Dataset& dataset, const RowMatrix<float>& points,
                                  const std::string& kind, double depth_tolerance = 0.03);

// Per anchor of a stage-1 model: the opacity-weighted majority of the ground-truth labels of its
// neural Gaussians (decoded at the first training view; their positions do not depend on the view),
// since Scaffold-GS's offsets can carry an anchor's Gaussians onto a neighbouring surface.
class ParameterStore;
std::vector<int> AnchorGroundTruth(const Dataset& dataset, const ParameterStore& stage1,
                                   const std::string& kind);

}  // namespace sg
