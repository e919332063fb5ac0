#include "experiments/sweep/metrics.h"

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io/json_file.h"

namespace fs = std::filesystem;

namespace sg::sweep {

const char* TableStageName(TableStage stage) {
  static const char* names[] = {"stage1", "stage2", "stage3", "eval"};
  return names[static_cast<int>(stage)];
}

const std::vector<MetricDef>& BuiltinMetrics() {
  static const std::vector<MetricDef> metrics = {
      {"selection_miou", "3D selection mIoU", "eval/lerf-ovs/metrics.json", "miou", 100, 2, true},
      {"selection_macc", "3D selection mAcc@0.25", "eval/lerf-ovs/metrics.json", "macc", 100, 2,
       true},
      {"semantic_miou", "semantic mIoU", "eval/semantic/metrics.json", "miou", 100, 2, true},
      {"semantic_macc", "semantic mAcc", "eval/semantic/metrics.json", "macc", 100, 2, true},
      {"scannet_miou", "ScanNet 2D mIoU", "eval/scannet/metrics.json", "miou", 100, 2, true},
      {"scannet_macc", "ScanNet 2D mAcc", "eval/scannet/metrics.json", "macc", 100, 2, true},
      {"scannet3d_miou", "ScanNet 3D mIoU (19 classes)", "eval/scannet-3d/metrics.json", "miou",
       100, 2, true},
      {"scannet3d_macc", "ScanNet 3D mAcc (19 classes)", "eval/scannet-3d/metrics.json", "macc",
       100, 2, true},
      {"amodal_iou", "partly hidden object amodal IoU", "eval/lerf-ovs/metrics.json",
       "amodal.0.amodal_iou", 100, 2, true},
      {"query_ms", "text to mask (ms)", "eval/lerf-ovs/metrics.json", "seconds_per_query", 1000, 1,
       false},
      {"scene_state_mb", "query-time scene state (MB)", "eval/lerf-ovs/metrics.json",
       "scene_state_mb", 1, 1, false},
      {"stage1_psnr", "test PSNR (dB)", "stage1/metrics.json", "mean_psnr", 1, 2, true},
      {"instance_ari", "instance-feature ARI", "stage1/metrics.json", "mean_instance_ari", 1, 3,
       true},
      {"part_ari", "part-feature ARI", "stage1/metrics.json", "mean_part_ari", 1, 3, true},
      {"anchors", "anchors", "stage1/metrics.json", "anchors", 1, 0, true},
      {"superg", "SuperGs", "stage2/metrics.json", "superg", 1, 0, true},
      {"superg_purity", "SuperG purity", "stage2/metrics.json", "purity", 1, 4, true},
      {"superg_ari", "SuperG instance ARI", "stage2/metrics.json", "instance_ari", 1, 3, true},
      {"instances", "instances", "stage2/metrics.json", "instances", 1, 0, true},
      {"stage3_loss", "stage-3 mean 1 - cos", "stage3/metrics.json", "loss", 1, 4, false},
      {"stage1_seconds", "stage 1 (s)", "step:stage1", "seconds", 1, 1, false},
      {"stage2_seconds", "stage 2 (s)", "step:stage2", "seconds", 1, 1, false},
      {"stage3_seconds", "stage 3 (s)", "step:stage3", "seconds", 1, 1, false},
      {"eval_seconds", "evaluation (s)", "step:eval", "seconds", 1, 1, false},
      {"stage1_peak_mb", "stage 1 peak memory (MB)", "step:stage1", "max_rss_mb", 1, 0, false},
      {"stage2_peak_mb", "stage 2 peak memory (MB)", "step:stage2", "max_rss_mb", 1, 0, false},
      {"stage3_peak_mb", "stage 3 peak memory (MB)", "step:stage3", "max_rss_mb", 1, 0, false},
      {"eval_peak_mb", "evaluation peak memory (MB)", "step:eval", "max_rss_mb", 1, 0, false},
  };
  return metrics;
}

MetricDef ResolveMetric(const std::string& name, const std::string& where) {
  for (const MetricDef& m : BuiltinMetrics())
    if (m.name == name) return m;
  const size_t colon = name.find(':');
  if (colon != std::string::npos && colon > 0 && colon + 1 < name.size()) {
    MetricDef m;
    m.name = m.label = name;
    m.file = name.substr(0, colon);
    m.key = name.substr(colon + 1);
    m.decimals = 4;
    return m;
  }
  std::string names;
  for (const MetricDef& m : BuiltinMetrics()) names += (names.empty() ? "" : ", ") + m.name;
  throw Error(where, "unknown metric '" + name + "' (built in: " + names +
                         "; or FILE:KEY of a run's metrics JSON)");
}

std::optional<double> ReadMetric(const MetricDef& metric, const RunFolders& folders) {
  fs::path file;
  if (metric.file.rfind("step:", 0) == 0) {
    for (int s = 0; s < kTableStages; ++s)
      if (metric.file.substr(5) == TableStageName(static_cast<TableStage>(s)))
        file = folders.steps[s] / "step.json";
  } else {
    file = folders.run / metric.file;
  }
  if (file.empty() || !fs::exists(file)) return std::nullopt;
  const nlohmann::json root = ReadJsonFile(file);
  const nlohmann::json* node = &root;
  size_t start = 0;
  while (start <= metric.key.size()) {
    const size_t dot = std::min(metric.key.find('.', start), metric.key.size());
    const std::string part = metric.key.substr(start, dot - start);
    if (node->is_object() && node->contains(part)) {
      node = &(*node)[part];
    } else if (node->is_array() && !part.empty() &&
               part.find_first_not_of("0123456789") == std::string::npos &&
               std::stoul(part) < node->size()) {
      node = &(*node)[std::stoul(part)];
    } else {
      return std::nullopt;
    }
    start = dot + 1;
  }
  if (!node->is_number()) return std::nullopt;
  return node->get<double>() * metric.scale;
}

}  // namespace sg::sweep
