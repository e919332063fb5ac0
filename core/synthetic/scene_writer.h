// `supergseg synth`: renders the synthetic scene and writes it in the formats real data comes in
// (COLMAP text model, PNG images, LangSplat language_features, LERF-OVS label JSONs,
// text_features.json, semantic label PNGs), plus ground truth per view, either as one scene folder
// or in the LERF-OVS release layout (OUT/<scene>/ and OUT/label/<scene>/), or as ScanNet's
// exported frames (core/synthetic/scannet_writer.h). The folder appears only when complete.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "core/synthetic/sam_simulator.h"

namespace sg::synthetic {

struct SynthOptions {
  std::string preset = "default";
  // "scene": one scene folder, or the release layout of a preset that has one; "scannet".
  std::string layout = "scene";
  uint64_t seed = 0;
  SamFaults faults;
  bool overwrite = false;  // replace an existing non-empty output folder
  // Called after each view with (views done, views in all).
  std::function<void(int, int)> progress;
};

struct SynthSummary {
  int train_views = 0, test_views = 0, masks = 0, points = 0;
  int objects = 0, stuff = 0, parts = 0;  // stuff: floor and wall
  int width = 0, height = 0;
  std::filesystem::path scene;   // the scene folder (out_dir, or out_dir/<scene> for a release)
  std::filesystem::path labels;  // relative to the scene, when not label/ inside it
};

SynthSummary GenerateSyntheticScene(const std::filesystem::path& out_dir,
                                    const SynthOptions& options);
// The same with a preset of the caller's, not a registered one (`options.preset` only labels it).
SynthSummary GenerateSyntheticScene(const std::filesystem::path& out_dir, const Preset& preset,
                                    const SynthOptions& options);

}  // namespace sg::synthetic
