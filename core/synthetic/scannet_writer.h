// `supergseg synth --layout scannet`: the synthetic scene as ScanNet's exported frames
// (core/io/scannet.h), so that the ScanNet reader and protocols run on a scene with known ground
// truth: color/<i>.jpg, depth/<i>.png (scene units as metres), pose/<i>.txt, intrinsic/,
// label-filt/<i>.png with raw ids and a scannetv2-labels.combined.tsv mapping each synthetic
// category onto the ScanNet class of its name (wall, floor, table), otherfurniture otherwise;
// <scene>_vh_clean_2.ply and .labels.ply from surface points of every view; language_features/,
// text_features.json (the vocabulary and the 20 ScanNet class names), gt/ (test views and every
// preset.ground_truth_every-th training view) and scene.json.
//
// Frames are numbered so that the paper's split (every 20th frame trains) gives the preset's: the
// k-th training view is frame 20k and the test views fall in between. Frame 1 repeats frame 0 with
// an all -inf pose, as ScanNet has where tracking was lost, which the reader must skip.
#pragma once

#include <filesystem>
#include <string>

#include "core/synthetic/scene_layout.h"
#include "core/synthetic/scene_writer.h"

namespace sg::synthetic {

// Writes into `dir`; `scene_name` names the mesh files (<scene_name>_vh_clean_2.ply).
SynthSummary WriteScanNetScene(const std::filesystem::path& dir, const std::string& scene_name,
                               const SceneLayout& layout, const Preset& preset,
                               const SynthOptions& options);

}  // namespace sg::synthetic
