#include "core/synthetic/scene_files.h"

#include <cstring>
#include <vector>

#include "core/io/image.h"
#include "core/io/npy.h"

namespace fs = std::filesystem;

namespace sg::synthetic {
namespace {

constexpr int kGeneratorVersion = 1;

NpyArray StackMasks(const std::vector<cv::Mat>& masks, int H, int W) {
  std::vector<uint8_t> data(masks.size() * H * W);
  for (size_t o = 0; o < masks.size(); ++o)
    std::memcpy(&data[o * H * W], masks[o].ptr<uint8_t>(), size_t(H) * W);
  return NpyArray::FromVector({static_cast<int64_t>(masks.size()), H, W}, data);
}

}  // namespace

ClassMap MakeClassMap(const SceneLayout& layout) {
  ClassMap map;
  for (const SceneObject& o : layout.objects)
    if (map.Find(o.category) < 0) map.classes.push_back(o.category);
  map.ignore_label = 255;
  return map;
}

nlohmann::json SceneJson(const SceneLayout& layout, const SynthOptions& options,
                         const Preset& preset, const std::string& layout_name) {
  nlohmann::json j;
  j["generator"] = "supergseg synth";
  j["generator_version"] = kGeneratorVersion;
  j["preset"] = options.preset;
  j["seed"] = options.seed;
  j["width"] = preset.width;
  j["height"] = preset.height;
  j["textured_detail"] = preset.detail;
  j["layout"] = layout_name;
  j["ground_truth_every"] = preset.ground_truth_every;
  j["partly_hidden_object"] = layout.partly_hidden_object;
  j["objects"] = nlohmann::json::array();
  for (size_t o = 0; o < layout.objects.size(); ++o) {
    nlohmann::json obj{
        {"id", o}, {"category", layout.objects[o].category}, {"stuff", layout.objects[o].stuff}};
    obj["parts"] = nlohmann::json::array();
    for (int p : layout.objects[o].parts)
      obj["parts"].push_back({{"id", p}, {"name", layout.parts[p].name}});
    j["objects"].push_back(obj);
  }
  j["gt_files"] = {
      {"depth", "gt/<view>_depth.npy: float32 (H, W) camera z, 0 where nothing is hit"},
      {"instance", "gt/<view>_instance.png: object id + 1, 0 for none"},
      {"part", "gt/<view>_part.png: global part id + 1, 0 for none"},
      {"visible", "gt/<view>_visible.npy: uint8 (objects, H, W) visible masks"},
      {"amodal", "gt/<view>_amodal.npy: uint8 (objects, H, W) unoccluded masks"},
      {"views", "every test view and every ground_truth_every-th training view"}};
  return j;
}

void WriteGroundTruth(const fs::path& gt_dir, const std::string& name, const SceneLayout& layout,
                      const RenderedView& r) {
  const int H = r.depth.rows, W = r.depth.cols;
  WriteNpy(gt_dir / (name + "_depth.npy"),
           NpyArray::FromVector({H, W},
                                std::vector<float>(r.depth.begin<float>(), r.depth.end<float>())));
  WritePng(gt_dir / (name + "_instance.png"), r.object_ids + 1);
  WritePng(gt_dir / (name + "_part.png"), r.part_ids + 1);
  std::vector<cv::Mat> visible(layout.objects.size());
  for (size_t o = 0; o < visible.size(); ++o)
    visible[o] = (r.object_ids == static_cast<int>(o)) / 255;
  WriteNpy(gt_dir / (name + "_visible.npy"), StackMasks(visible, H, W));
  WriteNpy(gt_dir / (name + "_amodal.npy"), StackMasks(r.amodal, H, W));
}

}  // namespace sg::synthetic
