// What a user takes away from a selection (`query --export DIR`, `click --export DIR`): the
// selected object as a standard 3DGS PLY, the rest of the scene without it (object removal), and
// its masks in every view:
//
//   DIR/object.ply                 the selection's neural Gaussians, decoded at the first training
//                                  view in their colours there, with superg, instance and part ids
//   DIR/scene_without_object.ply   every other anchor's Gaussians, the same way
//   DIR/masks/<view>_amodal.png    0/255 at the view's size: the selection rendered alone (alpha >
//                                  query.alpha_threshold), the mask the LERF-OVS protocol scores
//   DIR/masks/<view>_visible.png   0/255: where the selection shows in the whole scene
//
// Scaffold-GS's Gaussians depend on the view they are decoded for, so the PLYs are exact at that
// view and an approximation elsewhere.
#pragma once

#include <filesystem>
#include <vector>

#include "core/dataset.h"
#include "experiments/pipeline/stage2.h"

namespace sg {

struct SelectionExport {
  int object_gaussians = 0, rest_gaussians = 0, views = 0;
};

// `keep_anchor`: one flag per anchor of the run's stage-1 model. Writes into `dir` (created).
SelectionExport ExportSelection(const Dataset& dataset, const SuperGRun& run,
                                const std::vector<uint8_t>& keep_anchor, double alpha_threshold,
                                const std::filesystem::path& dir);

}  // namespace sg
