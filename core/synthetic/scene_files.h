// The files every layout of the synthetic scene shares (`supergseg synth`): the class map of its
// categories, scene.json (what the generator made) and the per-view ground truth in gt/.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/io/semantic_labels.h"
#include "core/synthetic/ray_caster.h"
#include "core/synthetic/scene_layout.h"
#include "core/synthetic/scene_writer.h"

namespace sg::synthetic {

// One class per distinct category, in object order (floor and wall first), ignore label 255.
ClassMap MakeClassMap(const SceneLayout& layout);

// scene.json; `layout_name` says which layout the files are in.
nlohmann::json SceneJson(const SceneLayout& layout, const SynthOptions& options,
                         const Preset& preset, const std::string& layout_name);

// gt/<name>_{depth.npy,instance.png,part.png,visible.npy,amodal.npy} (described in scene.json).
void WriteGroundTruth(const std::filesystem::path& gt_dir, const std::string& name,
                      const SceneLayout& layout, const RenderedView& render);

}  // namespace sg::synthetic
